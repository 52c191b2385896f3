//! Pedal to wheel torques: a rear-wheel-drive engine bounded by torque and power,
//! and friction brakes on all four wheels. No ABS, no ESC: the benchmark is about
//! what a driver (or a policy) does without them; both would act here, on the four
//! torques this module hands to the wheels.

use crate::wheel::WheelTorques;
use serde::{Deserialize, Serialize};

/// Drive and brake parameters of a BMW 320i-class car.
///
/// The drive is an ideal continuously variable transmission: the wheel torque is
/// bounded by the engine's peak torque through first gear and, at speed, by its peak
/// power. Numbers: a 2.0 l engine of 110 kW and 200 N·m, first gear ≈ 4.1, final
/// drive ≈ 2.8, driveline efficiency 0.9.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PowertrainParams {
    /// Largest drive torque summed over the driven (rear) wheels [N·m]
    /// (200 N·m × 4.1 × 2.8 × 0.9 ≈ 2,100 N·m). Raising it makes throttle spin the rear wheels sooner.
    pub max_drive_torque: f64,
    /// Largest drive power at the wheels [W] (110 kW × 0.9).
    pub max_drive_power: f64,
    /// Largest brake torque summed over all four wheels [N·m]: enough for about
    /// 1.1 g on a dry road, so a full pedal locks every wheel on the benchmark road.
    pub max_brake_torque: f64,
    /// Share of the brake torque on the front axle [0..1]. Raising it makes a panic
    /// stop lock the front first (the car ploughs) rather than the rear (it spins).
    pub brake_front_share: f64,
    /// Rolling resistance coefficient [N per N of load]: a torque c_rr·F_z·R resisting
    /// each wheel's rotation.
    pub rolling_resistance: f64,
}

impl Default for PowertrainParams {
    fn default() -> Self {
        Self {
            max_drive_torque: 2100.0,
            max_drive_power: 99_000.0,
            max_brake_torque: 4000.0,
            brake_front_share: 0.66,
            rolling_resistance: 0.012,
        }
    }
}

/// Spin rate below which the power bound is not applied [rad/s] (about 1.4 m/s of
/// road speed): it keeps P/ω finite at standstill, where the torque bound rules.
const POWER_LIMIT_MIN_SPIN: f64 = 4.0;

/// Torques on the four wheels (order of [`crate::chassis::WHEELS`]) for a pedal in
/// [−1, 1] (positive throttle, negative brake), the wheel spin rates [rad/s], the
/// wheel loads [N] and the wheel radius [m].
pub fn wheel_torques(
    p: &PowertrainParams,
    pedal: f64,
    wheel_speed: &[f64; 4],
    loads: &[f64; 4],
    radius: f64,
) -> [WheelTorques; 4] {
    let throttle = pedal.max(0.0);
    let brake = (-pedal).max(0.0);
    let rear_spin = 0.5 * (wheel_speed[2] + wheel_speed[3]);
    let axle_torque = throttle * p.max_drive_torque.min(p.max_drive_power / rear_spin.abs().max(POWER_LIMIT_MIN_SPIN));
    let brake_front = brake * p.max_brake_torque * p.brake_front_share * 0.5;
    let brake_rear = brake * p.max_brake_torque * (1.0 - p.brake_front_share) * 0.5;
    let mut out = [WheelTorques::default(); 4];
    for (i, t) in out.iter_mut().enumerate() {
        let front = i < 2;
        t.drive = if front { 0.0 } else { 0.5 * axle_torque };
        t.resist = if front { brake_front } else { brake_rear } + p.rolling_resistance * loads[i] * radius;
    }
    out
}
