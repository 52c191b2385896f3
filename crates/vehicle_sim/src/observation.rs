//! The observation vector (docs/benchmark.md, observation), float32, SI units:
//! 0 side slip β · 1 v_long · 2 a_long · 3 a_lat · 4 cross-track error d (left +) ·
//! 5 heading error ψ · 6 yaw rate · 7 steering-wheel angle · 8.. ray distances.

use crate::vehicle::VehicleState;

/// Index of each vehicle-state entry.
pub mod index {
    /// Side slip angle β [rad].
    pub const SIDE_SLIP: usize = 0;
    /// Longitudinal velocity [m/s].
    pub const V_LONG: usize = 1;
    /// Longitudinal acceleration [m/s²].
    pub const A_LONG: usize = 2;
    /// Lateral acceleration [m/s²].
    pub const A_LAT: usize = 3;
    /// Cross-track error from the starting lane's centre line, left positive [m].
    pub const CROSS_TRACK: usize = 4;
    /// Heading error to that line [rad].
    pub const HEADING: usize = 5;
    /// Yaw rate [rad/s].
    pub const YAW_RATE: usize = 6;
    /// Steering-wheel angle [rad].
    pub const STEER_WHEEL_ANGLE: usize = 7;
    /// First ray distance [m].
    pub const RAYS: usize = 8;

    /// The names of entries 0 … RAYS − 1, in order: the one list every other language
    /// reads (Python's `qcsac.sim.Obs`).
    pub const NAMES: [&str; RAYS] =
        ["side_slip", "v_long", "a_long", "a_lat", "cross_track", "heading", "yaw_rate", "steer_wheel_angle"];
}

/// Speed below which the side slip reads 0 [m/s]: the velocity direction is noise there.
pub const SIDE_SLIP_MIN_SPEED: f64 = 1.0;

/// β = atan2(v_lat, v_long), 0 below [`SIDE_SLIP_MIN_SPEED`].
pub fn side_slip(state: &VehicleState) -> f64 {
    if state.speed() < SIDE_SLIP_MIN_SPEED {
        return 0.0;
    }
    let (u, v) = state.body_velocity();
    v.atan2(u)
}

/// Heading wrapped to (−π, π].
pub fn wrapped_heading(yaw: f64) -> f64 {
    let (s, c) = yaw.sin_cos();
    s.atan2(c)
}

/// Writes entries 0..8 for `state`, with accelerations `accel` (long, lat) [m/s²] and
/// the starting lane's centre line at `lane_y` [m].
pub fn write_vehicle_state(state: &VehicleState, accel: (f64, f64), lane_y: f64, out: &mut [f32]) {
    let (u, _) = state.body_velocity();
    let values = [
        side_slip(state),
        u,
        accel.0,
        accel.1,
        state.y - lane_y,
        wrapped_heading(state.yaw),
        state.yaw_rate,
        state.steer_wheel_angle,
    ];
    for (o, v) in out.iter_mut().zip(values) {
        *o = v as f32;
    }
}
