//! The codes of `report_state` and `report_fault_code`.

/// `report_state` codes (documented in `scenarios/cpm/cpm.dbc`).
pub mod state {
    /// Holding the power-up position, waiting for the run button.
    pub const IDLE: u8 = 0;
    /// Reference move.
    pub const HOMING: u8 = 1;
    /// Contour moves.
    pub const MOVING: u8 = 2;
    /// All cycles done; holding the last position.
    pub const DONE: u8 = 3;
    /// Motor off after a following-error or limit trip.
    pub const TRIPPED: u8 = 4;
    /// The panel's inputs were refused; nothing moved.
    pub const REFUSED: u8 = 5;
}

/// `report_fault_code` codes.
pub mod fault {
    /// None.
    pub const NONE: u8 = 0;
    /// Following error beyond the limit.
    pub const FOLLOWING_ERROR: u8 = 1;
    /// Forward limit switch pressed while moving forward.
    pub const LIMIT_FWD: u8 = 2;
    /// Reverse limit switch pressed while moving in reverse (outside the reference move).
    pub const LIMIT_REV: u8 = 3;
    /// The reference move found no switch within its travel.
    pub const HOMING_FAILED: u8 = 4;
    /// Speed out of range.
    pub const BAD_SPEED: u8 = 5;
    /// An angle out of range or min >= max.
    pub const BAD_RANGE: u8 = 6;
    /// Cycles not a positive whole number.
    pub const BAD_CYCLES: u8 = 7;
}
