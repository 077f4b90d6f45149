//! The Robotiq 2F-85 gripper's interface, as its manual publishes it: Modbus frames and the
//! gripper's registers.
//!
//! - [`modbus`]: a sans-I/O codec for the two function codes the gripper uses (3, read
//!   holding registers; 16, write multiple registers) over RTU (serial, CRC-16) and TCP
//!   (the MBAP header), both ways (the driver's requests and the gripper's answers). It
//!   never allocates or panics: frames live in fixed buffers, and any byte string decodes
//!   to a frame, "need more bytes" or a named error.
//! - [`robotiq`]: the action request (rACT, rGTO, rATR, rPR, rSP, rFR) written from
//!   register 0x03E8 and the status (gACT, gGTO, gSTA, gOBJ, gFLT, gPR, gPO, gCU) read
//!   from 0x07D0, to and from register values.
//!
//! - [`simulated`]: a 2F-85 behind those registers (activation time, finger motion at the
//!   requested speed, stopping on an object, faults), for the gripper simulator to serve.
//!
//! - [`port`]: the byte pipes (a TCP stream; a serial line set raw 8N1 with termios; a
//!   pseudo-terminal pair for tests without an RS-485 adapter), with reads that wait at
//!   most a given time.
//! - [`client`]: one request, one answer within a timeout, over a port; garbage, bad
//!   CRCs, foreign units and late answers counted and skipped.
//!
//! The thread that polls the gripper is the executor's driver's; the codec itself does no
//! I/O.

pub mod client;
pub mod modbus;
pub mod port;
pub mod robotiq;
pub mod simulated;
