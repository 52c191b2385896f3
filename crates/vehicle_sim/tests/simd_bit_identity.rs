//! Contract: the vector tire kernels give the same bits as the scalar reference, at
//! every SIMD level this CPU supports: tire by tire on random and extreme slips,
//! loads and road frictions, and episode by episode through `BatchSim` (observations,
//! rewards, outcomes and the saved state) with the vector path on and forced off.

use rand::{Rng, SeedableRng};
use std::sync::Mutex;
use vehicle_sim::simd::{detected_simd_level, set_simd_level, SimdLevel};
use vehicle_sim::tire::{combined_force, combined_forces_at, combined_forces_scalar, TireForce, TireParams};
use vehicle_sim::{BatchSim, SimConfig, StepBuffers};

/// The vector levels this CPU can run (none without AVX2).
fn vector_levels() -> Vec<SimdLevel> {
    [SimdLevel::Avx2].into_iter().filter(|&l| l <= detected_simd_level()).collect()
}

fn bits(f: &TireForce) -> [u64; 3] {
    [f.fx.to_bits(), f.fy.to_bits(), f.slip_stiffness.to_bits()]
}

/// Slips and loads at the branch points of atan, sin/cos, the secant and the clamps,
/// and far beyond anything the car reaches.
const EDGES: [f64; 24] = [
    0.0,
    -0.0,
    5e-324,
    -5e-324,
    1e-300,
    -1e-300,
    1e-12,
    -1e-12,
    1e-9,
    -1e-9,
    1.000_000_000_000_001e-9,
    0.01,
    -0.05,
    0.66,
    -0.66,
    2.414_213_562_373_095,
    -2.414_213_562_373_095,
    1.0,
    -1.0,
    1e3,
    -1e6,
    1e12,
    1e200,
    -1e300,
];

/// A slip, a load or a road friction: an edge value, or a random one at any scale.
fn draw(rng: &mut impl Rng, edges: &[f64], scale: f64) -> f64 {
    match rng.random_range(0..4) {
        0 => edges[rng.random_range(0..edges.len())],
        1 => rng.random_range(-1.0..1.0) * scale,
        2 => rng.random_range(-1.0..1.0) * scale * 10f64.powi(rng.random_range(-8..8)),
        _ => rng.random_range(-1.0..1.0) * 10f64.powi(rng.random_range(-300..300)),
    }
}

/// The default and CommonRoad tires, and random perturbations of both (every
/// coefficient scaled by up to ±30%, offsets sometimes zero).
fn tire_sets(rng: &mut impl Rng) -> Vec<TireParams> {
    let mut sets = vec![TireParams::default(), TireParams::commonroad()];
    for i in 0..8 {
        let base = if i % 2 == 0 { TireParams::default() } else { TireParams::commonroad() };
        let mut json = serde_json::to_value(&base).unwrap();
        for v in json.as_object_mut().unwrap().values_mut() {
            let x = v.as_f64().unwrap() * rng.random_range(0.7..1.3);
            *v = serde_json::json!(x);
        }
        sets.push(serde_json::from_value(json).unwrap());
    }
    sets
}

#[test]
fn tire_forces_match_the_scalar_reference_bit_for_bit() {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
    let loads = [0.0, -0.0, -1.0, 1e-300, 3000.0, 8000.0, 1e9, -5e3];
    let frictions = [0.5, 1.0, 0.05, 1.5, 1e-3];
    for p in tire_sets(&mut rng) {
        for _ in 0..20_000 {
            let kappa: [f64; 4] = std::array::from_fn(|_| draw(&mut rng, &EDGES, 1.0));
            let alpha: [f64; 4] = std::array::from_fn(|_| draw(&mut rng, &EDGES, 0.5));
            let fz: [f64; 4] = std::array::from_fn(|_| draw(&mut rng, &loads, 6000.0));
            let mu = if rng.random_bool(0.5) {
                frictions[rng.random_range(0..frictions.len())]
            } else {
                rng.random_range(0.01..2.0)
            };
            let reference = combined_forces_scalar(&p, &kappa, &alpha, &fz, mu);
            for i in 0..4 {
                let single = combined_force(&p, kappa[i], alpha[i], fz[i], mu);
                assert_eq!(
                    bits(&single),
                    bits(&reference[i]),
                    "N = 1 vs N = 4, κ {kappa:?} α {alpha:?} F_z {fz:?} μ {mu}"
                );
            }
            for level in vector_levels() {
                let vector = combined_forces_at(level, &p, &kappa, &alpha, &fz, mu);
                for i in 0..4 {
                    assert_eq!(
                        bits(&vector[i]),
                        bits(&reference[i]),
                        "{level:?} tire {i}: {:?} vs {:?} at κ {kappa:?} α {alpha:?} F_z {fz:?} μ {mu} ({p:?})",
                        vector[i],
                        reference[i]
                    );
                }
            }
        }
    }
}

/// The SIMD level is process-wide; the tests that switch it take turns.
static LEVEL_SWITCH: Mutex<()> = Mutex::new(());

/// Every output of `steps` random-action steps of a batch, as bits.
fn episode_trace(config: &SimConfig, num_envs: usize, threads: usize, steps: usize, seed: u64) -> Vec<u64> {
    let mut sim = BatchSim::new(num_envs, seed, config.clone()).unwrap().with_threads(threads).unwrap();
    let mut buf = StepBuffers::new(num_envs, sim.observation_size());
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed ^ 0x5eed);
    let mut trace = Vec::new();
    for _ in 0..steps {
        // Uniform actions with full pedal and steering now and then, as exploration does.
        let actions: Vec<f32> = (0..num_envs * 2)
            .map(|_| {
                if rng.random_bool(0.1) {
                    [-1.0, 0.0, 1.0][rng.random_range(0..3)]
                } else {
                    rng.random_range(-1.0..=1.0)
                }
            })
            .collect();
        sim.step(&actions, &mut buf.outputs()).unwrap();
        let floats = buf.obs.iter().chain(&buf.final_obs).chain(&buf.reward).chain(&buf.reward_terms);
        trace.extend(floats.map(|x| u64::from(x.to_bits())));
        trace.extend(buf.outcome.iter().map(|&o| o as u64));
        trace.extend(buf.terminated.iter().zip(&buf.truncated).map(|(&a, &b)| u64::from(a) << 1 | u64::from(b)));
    }
    trace.extend(sim.save_state().bytes().map(u64::from));
    trace
}

/// The benchmark, the CommonRoad tire (all offsets on, so both weight normalisations
/// and S_vyκ run), and fuzzed road friction and kick impulses.
fn fuzzed_configs() -> Vec<SimConfig> {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
    let mut configs = vec![SimConfig::default()];
    let mut commonroad = SimConfig::default();
    commonroad.vehicle.tire = TireParams::commonroad();
    configs.push(commonroad);
    for _ in 0..2 {
        let mut c = SimConfig::default();
        c.road.friction = rng.random_range(0.2..1.2);
        c.scenario.kick_impulse_min = rng.random_range(0.0..1000.0);
        c.scenario.kick_impulse_max = c.scenario.kick_impulse_min + rng.random_range(0.0..2000.0);
        if rng.random_bool(0.5) {
            c.vehicle.tire = TireParams::commonroad();
        }
        configs.push(c);
    }
    configs
}

#[test]
fn episodes_match_with_simd_forced_off() {
    let _turn = LEVEL_SWITCH.lock().unwrap_or_else(|e| e.into_inner());
    let best = detected_simd_level();
    for (k, config) in fuzzed_configs().iter().enumerate() {
        let seed = 100 + k as u64;
        assert_eq!(set_simd_level(SimdLevel::Scalar), SimdLevel::Scalar);
        let reference = episode_trace(config, 24, 1, 400, seed);
        for level in vector_levels() {
            assert_eq!(set_simd_level(level), level);
            for threads in [1, 2] {
                assert!(
                    episode_trace(config, 24, threads, 400, seed) == reference,
                    "config {k}: {level:?} on {threads} threads"
                );
            }
        }
    }
    set_simd_level(best);
}

#[test]
fn forcing_a_level_caps_it_at_what_the_cpu_supports() {
    let _turn = LEVEL_SWITCH.lock().unwrap_or_else(|e| e.into_inner());
    let best = detected_simd_level();
    assert_eq!(set_simd_level(SimdLevel::Avx2), best);
    assert_eq!(vehicle_sim::simd::simd_level(), best);
    assert_eq!(set_simd_level(SimdLevel::Scalar), SimdLevel::Scalar);
    for level in [SimdLevel::Scalar, SimdLevel::Avx2] {
        assert_eq!(SimdLevel::from_name(level.name()), Some(level));
    }
    set_simd_level(best);
}
