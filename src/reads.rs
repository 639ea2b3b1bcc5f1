//! How often this thread has parsed a URDF file and read a scene file: a plan request should do each once
//! (`planning::context`), and its tests check that.

use std::cell::Cell;
use std::thread::LocalKey;

thread_local! {
    pub static URDF_PARSES: Cell<u64> = const { Cell::new(0) };
    pub static SCENE_READS: Cell<u64> = const { Cell::new(0) };
}

pub(crate) fn count(counter: &'static LocalKey<Cell<u64>>) {
    counter.with(|c| c.set(c.get() + 1));
}

/// The URDF files parsed and the scene files read on this thread so far.
pub fn on_this_thread() -> (u64, u64) {
    (URDF_PARSES.with(Cell::get), SCENE_READS.with(Cell::get))
}
