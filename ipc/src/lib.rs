//! The contract between the cell's processes: message types, service names and typed
//! iceoryx2 endpoints.
//!
//! - [`messages`]: `#[repr(C)]`, fixed-size, zero-copy message types. Enums travel as
//!   `u32` codes ([`codes`]) and every message has a `validate()` that a receiver calls
//!   before trusting it: another local process can write anything into shared memory.
//! - [`services`]: names (`cell/plan`, `cell/<arm>/trajectory`, `cell/<arm>/state`,
//!   `cell/<arm>/command`) and endpoint constructors with the QoS each needs, each paired
//!   with an event service so a process can block in a WaitSet instead of spinning.
//! - [`hermite`]: what waypoints mean between the knots (the cubic both sides use).
//! - [`supervision`]: how a process started by `cell run` notices its launcher died.
//! - [`FixedText`]: bounded UTF-8 text for names and reasons.
//! - [`wire`]: the same messages as explicit, versioned bytes for links between hosts.

pub mod codes;
pub mod hermite;
pub mod messages;
pub mod services;
pub mod supervision;
mod text;
pub mod wire;

pub use codes::*;
pub use messages::*;
pub use services::{Ipc, IpcError, ServiceNames};
pub use text::{FixedText, TextTooLong};
