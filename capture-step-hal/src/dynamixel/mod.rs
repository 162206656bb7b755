//! Dynamixel servos: the codec of Protocol 1.0 and 2.0 in layers (checksum → stuffing →
//! packet → instructions), the bus master and the servo models.

pub mod budget;
pub mod bus;
#[cfg(feature = "async")]
pub mod bus_async;
pub mod checksum;
pub mod models;
pub mod packet;
pub mod protocol1;
pub mod protocol2;
pub mod stuffing;
