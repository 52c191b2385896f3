//! The double-track vehicle: body, four wheels with their own spin, steering, and the
//! sub-step integrator that ties them together.
//!
//! One sub-step: the steering actuator moves; the wheel loads follow from the
//! accelerations of the previous sub-step (quasi-static transfer; the one-sub-step
//! lag breaks the algebraic loop loads → forces → accelerations → loads); each tire's
//! slips give its forces; the wheel spins advance implicitly (see [`crate::wheel`]);
//! the body advances by symplectic Euler with its velocity kept in the world frame, so
//! the frame rotation adds no energy.

use crate::aero::AeroParams;
use crate::chassis::{ChassisParams, WHEELS};
use crate::fastmath::{atan4, SinCosMemo};
use crate::powertrain::{wheel_torques, PowertrainParams};
use crate::steering::SteeringParams;
use crate::tire::{combined_forces, TireForce, TireParams};
use crate::wheel::{advance_spin, WheelParams, WheelTorques};
use serde::{Deserialize, Serialize};

/// Every parameter of the car. `Default` is the benchmark's BMW 320i.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VehicleParams {
    /// Mass, inertia, geometry, load transfer.
    pub chassis: ChassisParams,
    /// Wheel radius and spin inertia.
    pub wheel: WheelParams,
    /// Magic Formula coefficients, the same on all four tires.
    pub tire: TireParams,
    /// Drive, brakes, rolling resistance.
    pub powertrain: PowertrainParams,
    /// Steering actuator.
    pub steering: SteeringParams,
    /// Aerodynamic drag.
    pub aero: AeroParams,
    /// Slip computation (low-speed regularisation).
    pub slip: SlipParams,
}

/// How slips are computed near standstill.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SlipParams {
    /// Floor of the speed that divides the slip velocities [m/s]. Below it slips grow
    /// linearly with the slip velocity instead of jumping to ±1, which keeps the body
    /// modes at standstill (time constant ≈ m·v_floor/ΣK) resolvable by the sub-step.
    /// Lowering it sharpens low-speed behaviour and needs a smaller sub-step.
    pub speed_floor: f64,
    /// Body speed [m/s] below which a car with its wheels held still and no drive
    /// torque comes to rest exactly (static friction). Below it the locked tires
    /// would stop it within milliseconds anyway.
    pub rest_speed: f64,
}

impl Default for SlipParams {
    fn default() -> Self {
        Self { speed_floor: 1.0, rest_speed: 0.01 }
    }
}

/// The driver's commands during a sub-step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DriverInput {
    /// Pedal in [−1, 1]: positive throttle fraction, negative brake fraction.
    pub pedal: f64,
    /// Commanded steering-wheel rate [rad/s] (the actuator bounds it).
    pub steer_rate: f64,
}

/// State of the car. Positions and velocities are in the road (world) frame: x along
/// the road, y to its left, yaw counter-clockwise from the road direction.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct VehicleState {
    /// Centre of gravity position along the road [m].
    pub x: f64,
    /// Centre of gravity position across the road, left positive [m].
    pub y: f64,
    /// Heading [rad].
    pub yaw: f64,
    /// Centre of gravity velocity along the road [m/s].
    pub vx: f64,
    /// Centre of gravity velocity across the road [m/s].
    pub vy: f64,
    /// Yaw rate [rad/s].
    pub yaw_rate: f64,
    /// Wheel spin rates [rad/s], order of [`WHEELS`].
    pub wheel_speed: [f64; 4],
    /// Steering-wheel angle [rad].
    pub steer_wheel_angle: f64,
    /// Longitudinal acceleration at the centre of gravity in the body frame, as an
    /// accelerometer reads it, over the last sub-step [m/s²].
    pub a_long: f64,
    /// Lateral acceleration likewise (v̇_lat + v_long·yaw rate) [m/s²].
    pub a_lat: f64,
}

/// Sines and cosines one sub-step leaves for the next (see [`SinCosMemo`]).
#[derive(Clone, Copy, Debug, Default)]
pub struct SubstepMemo {
    /// Of the heading.
    pub yaw: SinCosMemo,
    /// Of the road-wheel angle.
    pub steer: SinCosMemo,
}

/// Tire loads and forces of one sub-step, for diagnostics and tests.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SubstepForces {
    /// Vertical loads [N].
    pub loads: [f64; 4],
    /// Forces in each wheel's frame.
    pub tires: [TireForce; 4],
}

impl VehicleState {
    /// The car at the centre of gravity position (x, y), heading along the road at
    /// `speed` [m/s], wheels rolling, steering centred, unaccelerated.
    pub fn rolling(x: f64, y: f64, speed: f64, radius: f64) -> Self {
        Self { x, y, vx: speed, wheel_speed: [speed / radius; 4], ..Self::default() }
    }

    /// Velocity in the body frame (v_long, v_lat) [m/s].
    pub fn body_velocity(&self) -> (f64, f64) {
        let (s, c) = self.yaw.sin_cos();
        (c * self.vx + s * self.vy, -s * self.vx + c * self.vy)
    }

    /// Speed of the centre of gravity [m/s].
    pub fn speed(&self) -> f64 {
        self.vx.hypot(self.vy)
    }

    /// Kinetic energy of body and wheels [J].
    pub fn kinetic_energy(&self, p: &VehicleParams) -> f64 {
        let body = 0.5 * p.chassis.mass * (self.vx * self.vx + self.vy * self.vy)
            + 0.5 * p.chassis.yaw_inertia * self.yaw_rate * self.yaw_rate;
        let wheels: f64 = self.wheel_speed.iter().map(|w| 0.5 * p.wheel.spin_inertia * w * w).sum();
        body + wheels
    }

    /// Advances the car by `dt` [s] on a road of friction factor `mu`, with an external
    /// force `rear_lateral_force` [N] along the road's y axis on the rear contact
    /// patches (the kick plate).
    pub fn substep(
        &mut self,
        p: &VehicleParams,
        input: DriverInput,
        rear_lateral_force: f64,
        mu: f64,
        dt: f64,
    ) -> SubstepForces {
        self.substep_memo(p, input, rear_lateral_force, mu, dt, &mut SubstepMemo::default())
    }

    /// [`VehicleState::substep`], reusing the sines and cosines of `memo`: a run of
    /// sub-steps that shares one evaluates the heading's once per sub-step, not twice.
    pub fn substep_memo(
        &mut self,
        p: &VehicleParams,
        input: DriverInput,
        rear_lateral_force: f64,
        mu: f64,
        dt: f64,
        memo: &mut SubstepMemo,
    ) -> SubstepForces {
        let c = &p.chassis;
        // 1. The steering wheel turns; the body velocity in the car's frame.
        self.steer_wheel_angle = p.steering.advance(self.steer_wheel_angle, input.steer_rate, dt);
        let road_wheel = memo.steer.sin_cos(p.steering.road_wheel_angle(self.steer_wheel_angle));
        let (sin_y, cos_y) = memo.yaw.sin_cos(self.yaw);
        let (u, v) = (cos_y * self.vx + sin_y * self.vy, -sin_y * self.vx + cos_y * self.vy);
        // 2. Loads, wheel torques and the four tires' slips; 3. their forces.
        let loads = c.wheel_loads(self.a_long, self.a_lat);
        let torques = wheel_torques(&p.powertrain, input.pedal, &self.wheel_speed, &loads, p.wheel.radius);
        let slips = self.tire_slips(p, u, v, road_wheel);
        let tires = combined_forces(&p.tire, &slips.kappa, &atan4(&slips.tan_alpha), &loads, mu);
        // 4. The forces on the body (tires, kick plate, drag); 5. the body moves.
        let (fx, fy, mz) = body_forces(p, &tires, &slips.steer, rear_lateral_force, (sin_y, cos_y), (u, v));
        self.integrate_body(c, (fx, fy, mz), (sin_y, cos_y), dt);
        // 6. The wheels spin up or down against the new body velocity.
        self.advance_wheels(p, memo, &slips, &tires, &torques, dt);
        self.settle_at_rest(p, &torques);
        SubstepForces { loads, tires }
    }

    /// Longitudinal slip κ, tan of the slip angle and the steer (sin, cos) of each tire, in
    /// the wheel frame (u along the wheel's heading, w to its left) at body velocity (u, v).
    #[inline(always)]
    fn tire_slips(&self, p: &VehicleParams, u: f64, v: f64, (sin_d, cos_d): (f64, f64)) -> Slips {
        let c = &p.chassis;
        let r = self.yaw_rate;
        let mut slips = Slips { kappa: [0.0; 4], tan_alpha: [0.0; 4], steer: [(0.0, 1.0); 4] };
        for (i, wheel) in WHEELS.iter().enumerate() {
            let (px, py) = c.wheel_position(*wheel);
            let (s, co) = if wheel.is_front() { (sin_d, cos_d) } else { (0.0, 1.0) };
            let (cu, cv) = (u - r * py, v + r * px);
            let (wu, wv) = (co * cu + s * cv, co * cv - s * cu);
            let inv = 1.0 / wu.abs().max(p.slip.speed_floor);
            slips.kappa[i] = (p.wheel.radius * self.wheel_speed[i] - wu) * inv;
            slips.tan_alpha[i] = wv * inv;
            slips.steer[i] = (s, co);
        }
        slips
    }

    /// Explicit Euler of the body under the total force (fx, fy) and yaw moment mz.
    #[inline(always)]
    fn integrate_body(
        &mut self,
        c: &ChassisParams,
        (fx, fy, mz): (f64, f64, f64),
        (sin_y, cos_y): (f64, f64),
        dt: f64,
    ) {
        self.a_long = fx / c.mass;
        self.a_lat = fy / c.mass;
        self.vx += (cos_y * self.a_long - sin_y * self.a_lat) * dt;
        self.vy += (sin_y * self.a_long + cos_y * self.a_lat) * dt;
        self.yaw_rate += mz / c.yaw_inertia * dt;
        self.x += self.vx * dt;
        self.y += self.vy * dt;
        self.yaw += self.yaw_rate * dt;
    }

    /// The wheels advance against the body velocity this sub-step reached, not the one
    /// it started from: the tire force is carried to the new slip along its stiffness.
    /// Against the old velocity the slip lags the body by a·dt/v, which near rest sags
    /// the braking deceleration by 15% at 1 ms.
    #[inline(always)]
    fn advance_wheels(
        &mut self,
        p: &VehicleParams,
        memo: &mut SubstepMemo,
        slips: &Slips,
        tires: &[TireForce; 4],
        torques: &[WheelTorques; 4],
        dt: f64,
    ) {
        let (c, radius) = (&p.chassis, p.wheel.radius);
        let (sin_y, cos_y) = memo.yaw.sin_cos(self.yaw);
        let u = cos_y * self.vx + sin_y * self.vy;
        let v = -sin_y * self.vx + cos_y * self.vy;
        let r = self.yaw_rate;
        for (i, wheel) in WHEELS.iter().enumerate() {
            let (px, py) = c.wheel_position(*wheel);
            let (s, co) = slips.steer[i];
            let wu = co * (u - r * py) + s * (v + r * px);
            let inv = 1.0 / wu.abs().max(p.slip.speed_floor);
            let kappa_now = (radius * self.wheel_speed[i] - wu) * inv;
            let f = tires[i];
            let fx_now = f.fx + f.slip_stiffness * (kappa_now - slips.kappa[i]);
            self.wheel_speed[i] =
                advance_spin(&p.wheel, self.wheel_speed[i], torques[i], fx_now, f.slip_stiffness * radius * inv, dt);
        }
    }

    /// Static friction: a car whose wheels the brakes (or rolling resistance) hold
    /// still and whose body has all but stopped, with no drive torque, is at rest,
    /// exactly. The tires alone would only let its speed decay exponentially, through
    /// subnormal floats, forever.
    fn settle_at_rest(&mut self, p: &VehicleParams, torques: &[WheelTorques; 4]) {
        let rest = p.slip.rest_speed;
        let half_length = 0.5 * p.chassis.length;
        if self.wheel_speed.iter().all(|&w| w == 0.0)
            && torques.iter().all(|t| t.drive == 0.0)
            && self.vx.hypot(self.vy) < rest
            && self.yaw_rate.abs() * half_length < rest
        {
            self.vx = 0.0;
            self.vy = 0.0;
            self.yaw_rate = 0.0;
            self.a_long = 0.0;
            self.a_lat = 0.0;
        }
    }
}

/// The four tires' slips as the sub-step computed them (see `VehicleState::tire_slips`).
struct Slips {
    kappa: [f64; 4],
    tan_alpha: [f64; 4],
    steer: [(f64, f64); 4],
}

/// Total force (body frame) and yaw moment on the body: the tires' forces turned out of
/// their wheels' frames, the kick plate's push at the rear axle, and drag.
#[inline(always)]
fn body_forces(
    p: &VehicleParams,
    tires: &[TireForce; 4],
    steer: &[(f64, f64); 4],
    rear_lateral_force: f64,
    (sin_y, cos_y): (f64, f64),
    (u, v): (f64, f64),
) -> (f64, f64, f64) {
    let c = &p.chassis;
    let (mut fx, mut fy, mut mz) = (0.0, 0.0, 0.0);
    for (i, wheel) in WHEELS.iter().enumerate() {
        let (px, py) = c.wheel_position(*wheel);
        let (s, co) = steer[i];
        let f = tires[i];
        let (bx, by) = (co * f.fx - s * f.fy, s * f.fx + co * f.fy);
        fx += bx;
        fy += by;
        mz += px * by - py * bx;
    }
    // The kick plate pushes both rear patches alike: a force at the rear axle centre.
    let (kx, ky) = (rear_lateral_force * sin_y, rear_lateral_force * cos_y);
    let (dx, dy) = p.aero.drag(u, v);
    fx += kx + dx;
    fy += ky + dy;
    mz -= c.cg_to_rear_axle * ky;
    (fx, fy, mz)
}
