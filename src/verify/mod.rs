//! Verification and measurement, kept out of the engine's way: the physics suite
//! ([`validate`], `spreadscope validate`), the speed-against-error report ([`accuracy`],
//! `spreadscope accuracy`) and the throughput cases ([`bench`], `spreadscope bench`). They
//! drive the engine through its public API; no engine module imports them (the one
//! exception is a unit test of the integrator, which borrows `bench`'s settle case). The
//! renderer's own fixtures (synthetic frames, goldens, the frame benchmark) stay in
//! `render/`, beside the private modules they draw with.

pub mod accuracy;
pub mod bench;
pub mod validate;
