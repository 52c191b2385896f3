//! Contract: benchmark v3's grip window (`vehicle_sim::benchmark`). A car past every
//! obstacle whose grip streak is not complete within 150 steps of the step in which its
//! rear passed the last one ends `no_grip` there, with −50; under v2 the same actions
//! run on. Nothing else about an episode depends on the version.

mod common;
use vehicle_sim::benchmark::GRIP_WINDOW;
use vehicle_sim::controller::CounterSteer;
use vehicle_sim::{Benchmark, Env, Outcome, SimConfig, Step};

/// A car that never counts as in grip (every step is a slide by this threshold), driven
/// straight past one obstacle in the next lane; each step with its rear x.
fn slide_past_an_obstacle(benchmark: Benchmark) -> (Vec<Step>, Vec<f64>, Env) {
    let mut config = SimConfig::of(benchmark);
    config.termination.grip_side_slip = 0.0;
    let mut env = common::env_with(config, &common::pin(0.0, &[(20.0, 2)]));
    let (mut steps, mut rear) = (Vec::new(), Vec::new());
    for _ in 0..700 {
        let step = env.step([0.0, 0.0]).unwrap();
        let c = env.config();
        rear.push(env.vehicle().x - 0.5 * c.vehicle.chassis.length);
        steps.push(step);
        if step.outcome != Outcome::Running {
            break;
        }
    }
    (steps, rear, env)
}

#[test]
fn a_car_that_never_regains_grip_ends_no_grip_150_steps_after_passing() {
    let (v3, rear, env) = slide_past_an_obstacle(Benchmark::V3);
    let last = v3.last().unwrap();
    assert_eq!(last.outcome, Outcome::NoGrip);
    assert!(last.outcome.is_terminal());
    assert_eq!(last.terms.terminal, -50.0);
    assert_eq!(last.reward, last.terms.total(&env.config().reward));
    // The rear (the car drives straight, so its rearmost corner is the body's rear)
    // passed the obstacle's far face in step `pass` (1-based); the episode ends 150
    // steps later.
    let c = env.config();
    let face = c.scenario.kick_plate_x + 20.0 + c.scenario.obstacle_length;
    let body_offset = c.vehicle.chassis.body_centre_offset();
    let pass = rear.iter().position(|&x| x + body_offset > face).unwrap() + 1;
    assert_eq!(v3.len(), pass + GRIP_WINDOW as usize);

    // Under v2 the same car runs on to the time limit, step for step the same.
    let (v2, _, _) = slide_past_an_obstacle(Benchmark::V2);
    assert_eq!(v2.last().unwrap().outcome, Outcome::Timeout);
    assert_eq!(v2.len(), 600);
    assert_eq!(&v2[..v3.len() - 1], &v3[..v3.len() - 1]);
}

#[test]
fn a_car_that_regains_grip_in_time_succeeds_in_both_versions_alike() {
    let run = |benchmark| {
        let config = SimConfig::of(benchmark);
        let mut env = common::env_with(config.clone(), &common::pin(900.0, &[(40.0, 2)]));
        let controller = CounterSteer::default();
        let mut steps = Vec::new();
        loop {
            let step = env.step(controller.act(env.observation(), &config.vehicle.steering)).unwrap();
            steps.push(step);
            if step.outcome != Outcome::Running {
                return steps;
            }
        }
    };
    let (v2, v3) = (run(Benchmark::V2), run(Benchmark::V3));
    assert_eq!(v3.last().unwrap().outcome, Outcome::Success);
    assert_eq!(v2, v3);
}

#[test]
fn failures_come_before_the_window_and_success_at_its_last_step_counts() {
    use vehicle_sim::outcome::{EndChecks, TerminationParams};
    let t = TerminationParams::default();
    let past =
        EndChecks { passed_obstacles: true, steps_since_pass: Some(GRIP_WINDOW), time: 10.0, ..Default::default() };
    assert_eq!(t.outcome(Benchmark::V3.grip_window(), &past), Outcome::NoGrip);
    assert_eq!(t.outcome(Benchmark::V2.grip_window(), &past), Outcome::Running);
    let inside = EndChecks { steps_since_pass: Some(GRIP_WINDOW - 1), ..past };
    assert_eq!(t.outcome(Benchmark::V3.grip_window(), &inside), Outcome::Running);
    let succeeding = EndChecks { grip_steps: t.grip_steps, ..past };
    assert_eq!(t.outcome(Benchmark::V3.grip_window(), &succeeding), Outcome::Success);
    let colliding = EndChecks { collided: true, ..past };
    assert_eq!(t.outcome(Benchmark::V3.grip_window(), &colliding), Outcome::Collision);
    // The window outranks the time limit: a window ending at the limit is no_grip.
    let at_limit = EndChecks { time: t.timeout, ..past };
    assert_eq!(t.outcome(Benchmark::V3.grip_window(), &at_limit), Outcome::NoGrip);
    assert_eq!(t.outcome(Benchmark::V2.grip_window(), &at_limit), Outcome::Timeout);
}

#[test]
fn a_saved_state_loads_only_into_a_batch_of_its_version() {
    use vehicle_sim::BatchSim;
    let v2 = BatchSim::new(2, 0, SimConfig::of(Benchmark::V2)).unwrap();
    let mut v3 = BatchSim::new(2, 0, SimConfig::of(Benchmark::V3)).unwrap();
    let message = v3.load_state(&v2.save_state()).unwrap_err().to_string();
    assert!(message.contains("benchmark v2") && message.contains("v3"), "{message}");
    let snapshot = v2.snapshot();
    let message = v3.restore(&snapshot).unwrap_err().to_string();
    assert!(message.contains("taken under benchmark v2") && message.contains("runs v3"), "{message}");
    // A state saved before versions were (format 2, no version) is v2's and loads into v2 alone.
    let old = v2.save_state().replacen("\"format\":3", "\"format\":2", 1).replacen("\"benchmark\":\"v2\",", "", 1);
    assert!(old.contains("\"format\":2") && !old.contains("benchmark"));
    let mut again = BatchSim::new(2, 0, SimConfig::of(Benchmark::V2)).unwrap();
    again.load_state(&old).unwrap();
    assert!(v3.load_state(&old).is_err());
}
