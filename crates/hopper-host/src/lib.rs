//! hopper-host: the host side both shells share, so that `hopper` and the Python module do
//! their files, threads, progress and cancellation one way.
//!
//! `hopper-core` stays pure (no files, threads, clocks or printing); this crate holds what the
//! shells need around it: atomic output files ([`files`]), the worker pool of `--jobs N` and a
//! parallel map over it that stops on a cancel flag and turns panics into errors
//! ([`parallel`]), and progress on stderr ([`progress`]). Each shell maps [`HostError`] to its
//! own errors (an exit code, a Python exception).

pub mod files;
pub mod parallel;
pub mod progress;

pub use files::{check_replace, folder_of, kind_of, lock_output, write_atomic, FileKind, LockError, OutputLock};
pub use parallel::{par_map, thread_pool, PoolLookahead};
pub use progress::Progress;

/// A host-side failure of a parallel map or of starting its threads.
#[derive(Debug, thiserror::Error)]
pub enum HostError {
    /// A core call failed (the first in item order), or a thread count was refused.
    #[error(transparent)]
    Core(#[from] hopper_core::CoreError),
    /// A worker panicked: a bug in hopper. Holds the panic's message.
    #[error("{0}")]
    Panicked(String),
    /// The operating system would not start the worker threads.
    #[error("starting threads: {0}")]
    Threads(String),
    /// The map was cancelled before every item finished (the cancel flag or the watcher).
    #[error("cancelled")]
    Cancelled,
}
