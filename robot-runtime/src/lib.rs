//! rpl-runtime: the robot side of rpl. Module map:
//!
//! - [`codec`]: the one shape of the devices' stream decoders: `push(bytes)`, then `next()`.
//! - [`drive`]: the robot's 10 Hz loop over its three serial ports (what `rpl-robot run` runs).
//! - [`control`]: the 10 Hz control loop, sans-IO (bytes and times in, Kobuki commands out), with its safety stops.
//! - `emulate` (the `emulators` feature; research on a host, never on a robot: `rpl-tools sim` and the tests
//!   enable it): the devices' side of the protocols: reply builders, emulated URG-04LX, Kobuki and DWM1001
//!   driven by a simulated world, the whole runtime against them over pseudo-terminals, and the simulator's
//!   truth fed to the safety filters (`Controller::filters_see`).
//! - [`hokuyo`]: the URG-04LX's SCIP 2.0, sans-IO: requests, replies with every checksum, scans, parameters.
//! - [`kobuki`]: the Kobuki base's serial protocol, sans-IO: framing, checksum, resynchronisation, every
//!   feedback sub-payload, the commands, and the official (v, ω) → (speed, radius) conversion.
//! - [`uwb`]: the DWM1001: TLV frames of dwm_pos_get / dwm_loc_get, shell and listener lines.
//! - [`odometry`]: the Kobuki's odometry (encoders, gyro) and its alignment with the UWB frame.
//! - [`perception`]: laser returns to obstacle features, the leg detector and the people tracker.
//! - [`serial`]: serial ports (opening with clear errors, timestamping reader threads).
//! - [`session`]: a run with its MCAP recording (raw bytes both ways, decoded topics), and replay.
//! - `rpl_record` (core/record): the MCAP topics and schemas of recordings, shared with the simulator, and a recorder.
//!
//! Codecs are sans-IO (bytes in, typed messages out; typed commands in, bytes out; no clock and no port
//! inside), in the two levels of smoltcp's wire layer: a checked view of a frame, and the meaning parsed from
//! it. They take arbitrary bytes: damage gives typed errors and resynchronisation, never a panic, and their
//! buffers are bounded.

/// The policy `rpl-robot` runs unless told otherwise: rpl-core's shipped policy ([`rpl_core::SHIPPED_POLICY`]).
pub use rpl_core::SHIPPED_POLICY as DEFAULT_POLICY;

pub mod codec;
pub mod control;
pub mod drive;
#[cfg(feature = "emulators")]
pub mod emulate;
pub mod hokuyo;
pub mod kobuki;
#[cfg(feature = "live")]
pub mod live;
pub mod odometry;
pub mod perception;
pub mod serial;
pub mod session;
pub mod timing;
pub mod uwb;
