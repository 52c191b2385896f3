//! Contract: wheel loads are the static axle split plus the quasi-static transfers,
//! with the right signs, always summing to m·g and never negative.

use vehicle_sim::chassis::{ChassisParams, GRAVITY};

#[test]
fn static_loads_follow_the_axle_split() {
    let c = ChassisParams::default();
    let [fl, fr, rl, rr] = c.wheel_loads(0.0, 0.0);
    let w = c.mass * GRAVITY;
    let l = c.wheelbase();
    assert!((fl - 0.5 * w * c.cg_to_rear_axle / l).abs() < 1e-9);
    assert!((rl - 0.5 * w * c.cg_to_front_axle / l).abs() < 1e-9);
    assert!((fl - fr).abs() < 1e-9 && (rl - rr).abs() < 1e-9);
    // The BMW's centre of gravity is ahead of mid-wheelbase: the front is heavier.
    assert!(fl > rl);
}

#[test]
fn transfers_have_the_right_signs_and_sizes() {
    let c = ChassisParams::default();
    let w = c.mass * GRAVITY;
    let s = c.wheel_loads(0.0, 0.0);
    // Braking (a_long < 0) loads the front by m·|a|·h/L.
    let b = c.wheel_loads(-3.0, 0.0);
    let dz = c.mass * 3.0 * c.cg_height / c.wheelbase();
    assert!(((b[0] + b[1]) - (s[0] + s[1]) - dz).abs() < 1e-9);
    // Turning left (a_lat > 0) loads the right wheels, the front axle taking its
    // roll-stiffness share.
    let t = c.wheel_loads(0.0, 4.0);
    assert!(t[1] > t[0] && t[3] > t[2]);
    let front = c.roll_stiffness_front_share * c.mass * 4.0 * c.cg_height / c.track_front;
    assert!(((t[1] - t[0]) - 2.0 * front).abs() < 1e-9);
    for (al, at) in [(0.0, 0.0), (-3.0, 0.0), (0.0, 4.0), (5.0, -4.9), (-30.0, 30.0), (30.0, -30.0)] {
        let loads = c.wheel_loads(al, at);
        assert!(loads.iter().all(|&f| f >= 0.0), "{loads:?}");
        assert!((loads.iter().sum::<f64>() - w).abs() < 1e-9 * w);
    }
    // An extreme lateral acceleration lifts the inner wheels: zero load, not negative.
    let lift = c.wheel_loads(0.0, 30.0);
    assert_eq!(lift[0], 0.0);
    assert_eq!(lift[2], 0.0);
}
