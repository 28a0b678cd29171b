//! Worker threads: the bound on their number, and the rayon pool a render runs on.
//!
//! More threads than cores only share the cores; a few more than the cores hide stalls, but
//! thousands of them (`--threads 10000`) spend longer being created, scheduled and joined
//! than a small render takes, and look like a hang. [`check_threads`] refuses more than
//! [`MAX_THREADS_PER_CORE`] per core, [`thread_pool`] builds a pool only within that bound,
//! and [`crate::run::render`] refuses to run on a larger pool.

use crate::error::{Error, Result};

/// The most worker threads per core a render accepts.
pub const MAX_THREADS_PER_CORE: usize = 4;

/// The cores this process may run on (`std::thread::available_parallelism`; 1 if unknown).
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// The most worker threads a render accepts: [`MAX_THREADS_PER_CORE`] × [`cores`].
pub fn max_threads() -> usize {
    MAX_THREADS_PER_CORE * cores()
}

/// Refuses 0 threads and more than [`max_threads`], with a message that gives the bound.
pub fn check_threads(threads: usize) -> Result<()> {
    if threads == 0 {
        return Err(Error::msg("the number of threads must be at least 1"));
    }
    let (cores, max) = (cores(), max_threads());
    if threads > max {
        return Err(Error::msg(format!(
            "{threads} threads is more than {MAX_THREADS_PER_CORE} per core: this machine has {cores} \
             core{}, so at most {max} threads (more only share the cores, and take longer to start \
             and stop than a small render takes)",
            if cores == 1 { "" } else { "s" }
        )));
    }
    Ok(())
}

/// A rayon pool of `threads` workers (`None`: one per core), after [`check_threads`].
pub fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        check_threads(n)?;
        b = b.num_threads(n);
    }
    let pool = b
        .build()
        .map_err(|e| Error::msg(format!("creating the thread pool: {e}")))?;
    // rayon's default may come from RAYON_NUM_THREADS: hold it to the same bound.
    check_threads(pool.current_num_threads())?;
    Ok(pool)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bound_is_four_threads_per_core() {
        assert!(check_threads(1).is_ok());
        assert!(check_threads(max_threads()).is_ok());
        let e = check_threads(max_threads() + 1).unwrap_err().to_string();
        assert!(
            e.contains("per core") && e.contains(&format!("at most {}", max_threads())),
            "{e}"
        );
        assert!(check_threads(0).is_err());
        assert!(thread_pool(Some(10_000)).is_err());
        assert_eq!(thread_pool(Some(1)).unwrap().current_num_threads(), 1);
    }
}
