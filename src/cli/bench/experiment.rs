//! The benchmarks' experiment runner, in the spirit of OMPL's `Benchmark`: every variant (a planner, a task with a
//! method, an objective) runs for seeds 1..=N in order, and each run leaves one record: its result, or why it has
//! none. Hooks before and after each variant (OMPL's pre- and post-run events) let a report show progress and
//! print a variant's rows as soon as its runs are done.

use rmplan::Result;

/// One run's result, or why it has none: a failure that the report counts, not one that ends the experiment.
pub type Outcome<T> = std::result::Result<T, String>;

/// What one run left.
pub struct Record<T> {
    pub seed: u64,
    pub outcome: Outcome<T>,
}

/// Every run of one variant, seeds in order.
pub struct Runs<'v, V, T> {
    pub variant: &'v V,
    pub records: Vec<Record<T>>,
}

impl<V, T> Runs<'_, V, T> {
    /// The successful runs' results, seeds in order.
    pub fn results(&self) -> impl Iterator<Item = &T> + '_ {
        self.records.iter().filter_map(|r| r.outcome.as_ref().ok())
    }

    /// The failed runs: the seed and why.
    pub fn failures(&self) -> impl Iterator<Item = (u64, &str)> + '_ {
        self.records.iter().filter_map(|r| r.outcome.as_ref().err().map(|e| (r.seed, e.as_str())))
    }
}

type Hook<'h, A> = Box<dyn FnMut(&A) + 'h>;

/// Variants × seeds 1..=`seeds`.
pub struct Experiment<'v, 'h, V, T> {
    variants: &'v [V],
    seeds: u64,
    before_variant: Option<Hook<'h, V>>,
    after_variant: Option<Hook<'h, Runs<'v, V, T>>>,
}

impl<'v, 'h, V, T> Experiment<'v, 'h, V, T> {
    pub fn new(variants: &'v [V], seeds: u64) -> Self {
        Experiment { variants, seeds, before_variant: None, after_variant: None }
    }

    /// Call `hook` before a variant's first run.
    pub fn before_each_variant(mut self, hook: impl FnMut(&V) + 'h) -> Self {
        self.before_variant = Some(Box::new(hook));
        self
    }

    /// Call `hook` with a variant's runs once its last run is done.
    pub fn after_each_variant(mut self, hook: impl FnMut(&Runs<'v, V, T>) + 'h) -> Self {
        self.after_variant = Some(Box::new(hook));
        self
    }

    /// Run every variant with every seed. `run_once` gives `Ok(Err(why))` for a failed run, which is recorded, and
    /// `Err` for an error that ends the experiment at once.
    pub fn run(mut self, mut run_once: impl FnMut(&V, u64) -> Result<Outcome<T>>) -> Result<Vec<Runs<'v, V, T>>> {
        let mut all = Vec::with_capacity(self.variants.len());
        for variant in self.variants {
            if let Some(hook) = self.before_variant.as_mut() {
                hook(variant);
            }
            let mut records = Vec::new();
            for seed in 1..=self.seeds {
                records.push(Record { seed, outcome: run_once(variant, seed)? });
            }
            let runs = Runs { variant, records };
            if let Some(hook) = self.after_variant.as_mut() {
                hook(&runs);
            }
            all.push(runs);
        }
        Ok(all)
    }
}
