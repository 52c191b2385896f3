//! Fork recovery. A forked child inherits the batch but not its rayon worker threads;
//! handing work to that pool would wait forever (the tokenizers deadlock). Each batch
//! remembers the process that built its pool; in any other process it first gets a
//! new pool, carrying its exact state over, and leaks the dead one (dropping it would
//! signal threads that do not exist, under locks that may have been held at the fork).

use vehicle_sim::{BatchSim, Result};

/// The process a batch's thread pool belongs to.
#[derive(Debug)]
pub struct PoolOwner {
    pid: u32,
}

impl PoolOwner {
    /// The current process.
    pub fn current() -> Self {
        Self { pid: std::process::id() }
    }

    /// Makes `sim`'s pool usable in this process: a no-op in the process that built
    /// it, a rebuild (same threads, same state) in a forked child.
    pub fn adopt(&mut self, sim: &mut BatchSim, threads: usize) -> Result<()> {
        let pid = std::process::id();
        if pid == self.pid {
            return Ok(());
        }
        let snapshot = sim.snapshot();
        let mut fresh = BatchSim::new(sim.num_envs(), 0, sim.config().clone())?.with_threads(threads)?;
        fresh.restore(&snapshot)?;
        std::mem::forget(std::mem::replace(sim, fresh));
        self.pid = pid;
        Ok(())
    }
}
