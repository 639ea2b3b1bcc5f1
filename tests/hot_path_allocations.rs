//! The RM hot path allocates nothing: a counting global allocator watches RM, RM + gradient and the worst-case
//! direction once the workspace exists.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::Vector3;
use rmplan::{reflected_mass, reflected_mass_gradient, worst_case, ChainSpec, RmOptions, RobotModel, Workspace};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn rm_value_gradient_and_worst_case_do_not_allocate() {
    let dir = env!("CARGO_MANIFEST_DIR");
    for (urdf, tip, q) in [
        ("ur5.urdf", None, vec![1.383, -0.933, -1.989, -1.790, 1.571, -0.188]),
        ("panda.urdf", Some("panda_hand_tcp"), vec![0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]),
    ] {
        let model = RobotModel::from_urdf_file(format!("{dir}/robots/{urdf}"), &ChainSpec::new(None, tip)).unwrap();
        let mut ws = Workspace::new(&model);
        let mut grad = vec![0.0; model.dof()];
        let (u, tip, opts) = (Vector3::new(0.6, 0.0, 0.8), model.tip_point(), RmOptions::default());
        let before = ALLOCATIONS.load(Ordering::SeqCst);
        let mut sum = 0.0;
        for _ in 0..100 {
            sum += reflected_mass(&model, &mut ws, &q, &u, &tip, &opts).unwrap().value;
            sum += reflected_mass_gradient(&model, &mut ws, &q, &u, &tip, &opts, &mut grad).unwrap().value;
            sum += worst_case(&model, &mut ws, &q, &tip, &opts).unwrap().rm.value;
        }
        let after = ALLOCATIONS.load(Ordering::SeqCst);
        assert!(sum > 0.0);
        assert_eq!(after - before, 0, "{urdf}: the hot path allocated {} times", after - before);
    }
}
