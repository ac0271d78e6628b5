//! Reference controllers: faithful translations of the source theses' controllers.

pub mod servo_pi;
