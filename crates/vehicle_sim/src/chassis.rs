//! Rigid body of the car and its quasi-static wheel loads.
//!
//! The body is planar (x forward, y left, yaw counter-clockwise); pitch and roll are
//! not states, their effect is the load transferred between the wheels by the
//! accelerations: longitudinal m·a_x·h/L between the axles, lateral m·a_y·h/t across
//! each axle, split between the axles by the roll stiffness distribution.

use serde::{Deserialize, Serialize};

/// Standard gravity [m/s²].
pub const GRAVITY: f64 = 9.81;

/// Wheel order used everywhere: front-left, front-right, rear-left, rear-right.
pub const WHEELS: [Wheel; 4] = [Wheel::FrontLeft, Wheel::FrontRight, Wheel::RearLeft, Wheel::RearRight];

/// One of the four wheels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wheel {
    /// Front axle, left side.
    FrontLeft,
    /// Front axle, right side.
    FrontRight,
    /// Rear axle, left side.
    RearLeft,
    /// Rear axle, right side.
    RearRight,
}

impl Wheel {
    /// True for the steered, front-axle wheels.
    pub fn is_front(self) -> bool {
        matches!(self, Wheel::FrontLeft | Wheel::FrontRight)
    }
}

/// Body parameters. `Default` is the BMW 320i of the CommonRoad vehicle models
/// (`parameters_vehicle2.yaml`: m, I_z, a, b, h_s, T_f, T_r, l, w).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ChassisParams {
    /// Total mass [kg]. Raising it lowers every acceleration the tires can give.
    pub mass: f64,
    /// Yaw moment of inertia about the centre of gravity [kg·m²]. Raising it slows
    /// both the spin the kick starts and its correction.
    pub yaw_inertia: f64,
    /// Centre of gravity to front axle [m].
    pub cg_to_front_axle: f64,
    /// Centre of gravity to rear axle [m].
    pub cg_to_rear_axle: f64,
    /// Centre of gravity height [m]. Raising it raises every load transfer.
    pub cg_height: f64,
    /// Front track width [m].
    pub track_front: f64,
    /// Rear track width [m].
    pub track_rear: f64,
    /// Body length [m]; the body is centred on the wheelbase midpoint (CommonRoad
    /// gives no overhangs).
    pub length: f64,
    /// Body width [m].
    pub width: f64,
    /// Share of the lateral load transfer taken by the front axle, from the front
    /// share of the roll stiffness [0..1]. Raising it makes the car understeer more.
    pub roll_stiffness_front_share: f64,
}

impl Default for ChassisParams {
    fn default() -> Self {
        Self {
            mass: 1093.3,
            yaw_inertia: 1791.6,
            cg_to_front_axle: 1.1562,
            cg_to_rear_axle: 1.4227,
            cg_height: 0.5749,
            track_front: 1.387,
            track_rear: 1.364,
            length: 4.508,
            width: 1.61,
            roll_stiffness_front_share: 0.55,
        }
    }
}

impl ChassisParams {
    /// Wheelbase L [m].
    pub fn wheelbase(&self) -> f64 {
        self.cg_to_front_axle + self.cg_to_rear_axle
    }

    /// Position of the body's geometric centre ahead of the centre of gravity [m].
    pub fn body_centre_offset(&self) -> f64 {
        0.5 * (self.cg_to_front_axle - self.cg_to_rear_axle)
    }

    /// Distance from the centre of gravity to the front bumper [m].
    pub fn cg_to_front_bumper(&self) -> f64 {
        self.body_centre_offset() + 0.5 * self.length
    }

    /// Wheel contact point in the body frame, relative to the centre of gravity [m].
    pub fn wheel_position(&self, wheel: Wheel) -> (f64, f64) {
        match wheel {
            Wheel::FrontLeft => (self.cg_to_front_axle, 0.5 * self.track_front),
            Wheel::FrontRight => (self.cg_to_front_axle, -0.5 * self.track_front),
            Wheel::RearLeft => (-self.cg_to_rear_axle, 0.5 * self.track_rear),
            Wheel::RearRight => (-self.cg_to_rear_axle, -0.5 * self.track_rear),
        }
    }

    /// Vertical wheel loads [N] (order of [`WHEELS`]) under body-frame accelerations
    /// `a_long`, `a_lat` [m/s²] at the centre of gravity. They always sum to m·g; a
    /// wheel that would lift carries zero and its axle partner the axle's whole load.
    pub fn wheel_loads(&self, a_long: f64, a_lat: f64) -> [f64; 4] {
        let m = self.mass;
        let l = self.wheelbase();
        let h = self.cg_height;
        let total = m * GRAVITY;
        let front = (m * GRAVITY * self.cg_to_rear_axle - m * a_long * h) / l;
        let front = front.clamp(0.0, total);
        let rear = total - front;
        // Positive a_lat (turning left) loads the right wheels.
        let lat = m * a_lat * h;
        let d_front = self.roll_stiffness_front_share * lat / self.track_front;
        let d_rear = (1.0 - self.roll_stiffness_front_share) * lat / self.track_rear;
        let split = |axle: f64, transfer: f64| {
            let left = (0.5 * axle - transfer).clamp(0.0, axle);
            [left, axle - left]
        };
        let [fl, fr] = split(front, d_front);
        let [rl, rr] = split(rear, d_rear);
        [fl, fr, rl, rr]
    }
}
