//! How work is split across rayon's threads: shared by the batch solve and the waypoint
//! optimiser, which both solve many segments at once.

/// Problems per rayon task: small batches (a plan's segments) stay on one thread,
/// where waking the pool would cost more than the solves.
pub(crate) const MIN_PER_TASK: usize = 128;
