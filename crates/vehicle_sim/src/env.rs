//! One benchmark episode runner: reset draws (or takes) a scenario, step applies an
//! action for one control period of physics sub-steps and reports the observation,
//! the reward terms and the outcome. `Clone` is the snapshot: a clone stepped with
//! the same actions gives bit-identical results.

use crate::config::{SimConfig, ACTION_SIZE};
use crate::error::{Result, SimError};
use crate::observation::{index, side_slip, write_vehicle_state};
use crate::outcome::{EndChecks, Outcome};
use crate::reward::{RewardInputs, RewardTerms};
use crate::rng::env_rng;
use crate::scenario::{Scenario, ScenarioPin};
use crate::sensor::RaySensor;
use crate::vehicle::{DriverInput, SubstepMemo, VehicleState};
use crate::world::{footprint_corners, World};
use parry2d_f64::math::{Isometry, Vector};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// The kick plate's pulse: armed until the rear axle crosses the plate, then a
/// constant force for the pulse duration. The crossing is located within its
/// sub-step and each sub-step gets the force times its overlap with the pulse, so
/// the impulse is exact and its timing does not depend on the sub-step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
struct KickPulse {
    triggered: bool,
    /// Time since the pulse began, at the start of the coming sub-step [s]; negative
    /// while the crossing lies within it.
    elapsed: f64,
}

/// Everything of an env that changes: what a saved state holds. The world is rebuilt
/// from the scenario, the configuration comes from the batch it is loaded into.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct EnvState {
    index: usize,
    rng: Pcg64,
    vehicle: VehicleState,
    scenario: Scenario,
    steps: u32,
    kick: KickPulse,
    grip_steps: u32,
    slow_steps: u32,
    /// Absent from states saved before v3 (all of them v2 states, which never read it).
    #[serde(default)]
    pass_step: Option<u32>,
    obs: Vec<f32>,
}

/// What one step produced (the observation is in [`Env::observation`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// R_tot.
    pub reward: f64,
    /// The four unweighted terms.
    pub terms: RewardTerms,
    /// How the episode stands.
    pub outcome: Outcome,
}

/// A single benchmark environment.
#[derive(Clone, Debug)]
pub struct Env {
    config: Arc<SimConfig>,
    sensor: Arc<RaySensor>,
    world: World,
    index: usize,
    rng: Pcg64,
    state: VehicleState,
    scenario: Scenario,
    lane_y: f64,
    steps: u32,
    kick: KickPulse,
    grip_steps: u32,
    /// Consecutive steps below the stall speed.
    slow_steps: u32,
    /// The step in which the rear first passed every obstacle (the grip window's start).
    pass_step: Option<u32>,
    obs: Vec<f32>,
}

impl Env {
    /// A validated env seeded from (`seed`, `index`), reset once with a drawn scenario.
    pub fn new(config: SimConfig, seed: u64, index: usize) -> Result<Self> {
        config.validate()?;
        let sensor = Arc::new(RaySensor::new(&config.sensor));
        Ok(Self::with_shared(Arc::new(config), sensor, seed, index))
    }

    /// Like [`Env::new`] for a config already validated and shared by a batch.
    pub(crate) fn with_shared(config: Arc<SimConfig>, sensor: Arc<RaySensor>, seed: u64, index: usize) -> Self {
        let mut rng = env_rng(seed, index as u64);
        let scenario = config.scenario.sample(&config.road, &mut rng, None);
        let world = World::new(&config.road, &config.scenario, &scenario);
        let mut env = Self {
            obs: vec![0.0; config.observation_size()],
            config,
            sensor,
            index,
            rng,
            state: VehicleState::default(),
            scenario,
            world,
            lane_y: 0.0,
            steps: 0,
            kick: KickPulse::default(),
            grip_steps: 0,
            slow_steps: 0,
            pass_step: None,
        };
        env.start_episode();
        env
    }

    /// Restarts the random stream from (`seed`, this env's index).
    pub fn reseed(&mut self, seed: u64) {
        self.rng = env_rng(seed, self.index as u64);
    }

    /// Starts an episode; `pin` fixes any scenario elements. Returns the observation.
    pub fn reset(&mut self, pin: Option<&ScenarioPin>) -> Result<&[f32]> {
        if let Some(pin) = pin {
            pin.validate(&self.config.road, None)?;
        }
        self.reset_validated(pin);
        Ok(&self.obs)
    }

    pub(crate) fn reset_validated(&mut self, pin: Option<&ScenarioPin>) {
        let c = &self.config;
        self.scenario = c.scenario.sample(&c.road, &mut self.rng, pin);
        self.world = World::new(&c.road, &c.scenario, &self.scenario);
        self.start_episode();
    }

    fn start_episode(&mut self) {
        let c = &self.config;
        self.lane_y = c.road.lane_centre(self.scenario.ego_lane);
        self.state = VehicleState::rolling(0.0, self.lane_y, c.scenario.initial_speed, c.vehicle.wheel.radius);
        self.steps = 0;
        self.kick = KickPulse::default();
        self.grip_steps = 0;
        self.slow_steps = 0;
        self.pass_step = None;
        self.observe((0.0, 0.0));
    }

    /// Applies `action` = [pedal, steering-wheel rate], each in [−1, 1] (values
    /// outside are clipped; NaN or ±inf is an error) for one control period.
    pub fn step(&mut self, action: [f32; ACTION_SIZE]) -> Result<Step> {
        if let Some(component) = action.iter().position(|a| !a.is_finite()) {
            return Err(SimError::NonFiniteAction { env: self.index, component });
        }
        Ok(self.step_finite(action))
    }

    pub(crate) fn step_finite(&mut self, action: [f32; ACTION_SIZE]) -> Step {
        let c = Arc::clone(&self.config);
        let v = &c.vehicle;
        let dt = c.timing.physics_dt;
        let substeps = c.substeps();
        let input = DriverInput {
            pedal: f64::from(action[0]).clamp(-1.0, 1.0),
            steer_rate: f64::from(action[1]).clamp(-1.0, 1.0) * v.steering.max_rate,
        };
        let x0 = self.state.x;
        let steer0 = self.state.steer_wheel_angle;
        let (mut sum_long, mut sum_lat) = (0.0, 0.0);
        let mut memo = SubstepMemo::default();
        for _ in 0..substeps {
            let force = self.kick_force(dt);
            self.state.substep_memo(v, input, force, c.road.friction, dt, &mut memo);
            sum_long += self.state.a_long;
            sum_lat += self.state.a_lat;
        }
        self.steps += 1;
        let n = f64::from(substeps);
        let accel = (sum_long / n, sum_lat / n);
        self.observe(accel);

        let beta = side_slip(&self.state);
        if self.kick.triggered {
            self.grip_steps = if beta.abs() < c.termination.grip_side_slip { self.grip_steps + 1 } else { 0 };
        }
        self.slow_steps = if self.state.speed() < c.termination.stall_speed { self.slow_steps + 1 } else { 0 };
        let pose = self.footprint_pose();
        let half = (0.5 * v.chassis.length, 0.5 * v.chassis.width);
        let rear_x = footprint_corners(&pose, half).iter().map(|p| p.x).fold(f64::INFINITY, f64::min);
        let passed_obstacles = rear_x > self.world.last_obstacle_end();
        if passed_obstacles && self.pass_step.is_none() {
            self.pass_step = Some(self.steps);
        }
        let outcome = c.termination.outcome(
            c.benchmark.grip_window(),
            &EndChecks {
                collided: self.world.hits_obstacle(&pose, half),
                off_road: self.world.off_road(&pose, half),
                side_slip: beta,
                grip_steps: self.grip_steps,
                passed_obstacles,
                slow_time: f64::from(self.slow_steps) * c.timing.control_dt,
                steps_since_pass: self.pass_step.map(|at| self.steps - at),
                time: self.time(),
            },
        );
        let min_ray = self.obs[index::RAYS..].iter().fold(f32::INFINITY, |m, &d| m.min(d));
        let terms = RewardTerms::new(
            &c.reward,
            &RewardInputs {
                min_ray_distance: f64::from(min_ray),
                progress: self.state.x - x0,
                cross_track: self.state.y - self.lane_y,
                acceleration: accel.0.hypot(accel.1),
                side_slip: beta,
                mean_steer_rate: (self.state.steer_wheel_angle - steer0) / c.timing.control_dt,
                terminal: outcome.terminal_sign(),
            },
        );
        Step { reward: terms.total(&c.reward), terms, outcome }
    }

    /// The mean kick force over the coming sub-step [N], arming the pulse when the
    /// rear axle will cross the plate within it.
    fn kick_force(&mut self, dt: f64) -> f64 {
        let c = &self.config;
        let duration = c.scenario.kick_duration;
        if !self.kick.triggered {
            let s = &self.state;
            let l_r = c.vehicle.chassis.cg_to_rear_axle;
            let (sin_y, cos_y) = s.yaw.sin_cos();
            let rear_x = s.x - l_r * cos_y;
            let rear_vx = s.vx + l_r * sin_y * s.yaw_rate;
            if rear_x + rear_vx.max(0.0) * dt < c.scenario.kick_plate_x {
                return 0.0;
            }
            let lead = if rear_vx > 0.0 { ((c.scenario.kick_plate_x - rear_x) / rear_vx).clamp(0.0, dt) } else { 0.0 };
            self.kick = KickPulse { triggered: true, elapsed: -lead };
        }
        let start = self.kick.elapsed;
        self.kick.elapsed += dt;
        let overlap = ((start + dt).min(duration) - start.max(0.0)).max(0.0);
        self.scenario.kick_impulse / duration * overlap / dt
    }

    fn footprint_pose(&self) -> Isometry<f64> {
        let off = self.config.vehicle.chassis.body_centre_offset();
        let (s, co) = self.state.yaw.sin_cos();
        Isometry::new(Vector::new(self.state.x + off * co, self.state.y + off * s), self.state.yaw)
    }

    fn observe(&mut self, accel: (f64, f64)) {
        let (s, co) = self.state.yaw.sin_cos();
        let reach = self.config.vehicle.chassis.cg_to_front_bumper();
        let bumper = (self.state.x + reach * co, self.state.y + reach * s);
        let (head, rays) = self.obs.split_at_mut(index::RAYS);
        write_vehicle_state(&self.state, accel, self.lane_y, head);
        self.sensor.scan(&self.world, bumper, self.state.yaw, rays);
    }

    /// The current observation.
    pub fn observation(&self) -> &[f32] {
        &self.obs
    }

    /// The car's state.
    pub fn vehicle(&self) -> &VehicleState {
        &self.state
    }

    /// The car's state, for tests and studies that start from a chosen state.
    pub fn vehicle_mut(&mut self) -> &mut VehicleState {
        &mut self.state
    }

    /// This episode's scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The configuration.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// Episode time [s].
    pub fn time(&self) -> f64 {
        f64::from(self.steps) * self.config.timing.control_dt
    }

    /// Steps taken in this episode.
    pub fn steps(&self) -> u32 {
        self.steps
    }

    /// The benchmark version whose rules this env plays by.
    pub fn benchmark(&self) -> crate::benchmark::Benchmark {
        self.config.benchmark
    }

    /// True once the rear axle has crossed the kick plate.
    pub fn kicked(&self) -> bool {
        self.kick.triggered
    }

    pub(crate) fn shares_config(&self, config: &Arc<SimConfig>) -> bool {
        Arc::ptr_eq(&self.config, config) || *self.config == **config
    }

    /// Everything of this env that changes, as plain data.
    pub(crate) fn saved_state(&self) -> EnvState {
        EnvState {
            index: self.index,
            rng: self.rng.clone(),
            vehicle: self.state.clone(),
            scenario: self.scenario.clone(),
            steps: self.steps,
            kick: self.kick,
            grip_steps: self.grip_steps,
            slow_steps: self.slow_steps,
            pass_step: self.pass_step,
            obs: self.obs.clone(),
        }
    }

    /// Takes over a saved state; the world and lane follow from its scenario.
    pub(crate) fn load_state(&mut self, saved: EnvState) -> Result<()> {
        let c = &self.config;
        let pin = ScenarioPin {
            kick_impulse: Some(saved.scenario.kick_impulse),
            obstacles: Some(saved.scenario.obstacles.clone()),
            ego_lane: Some(saved.scenario.ego_lane),
        };
        pin.validate(&c.road, Some(self.index))?;
        if saved.obs.len() != c.observation_size() {
            return Err(SimError::SnapshotMismatch(format!("env {} has a different observation size", self.index)));
        }
        self.world = World::new(&c.road, &c.scenario, &saved.scenario);
        self.lane_y = c.road.lane_centre(saved.scenario.ego_lane);
        self.index = saved.index;
        self.rng = saved.rng;
        self.state = saved.vehicle;
        self.scenario = saved.scenario;
        self.steps = saved.steps;
        self.kick = saved.kick;
        self.grip_steps = saved.grip_steps;
        self.slow_steps = saved.slow_steps;
        self.pass_step = saved.pass_step;
        self.obs = saved.obs;
        Ok(())
    }
}
