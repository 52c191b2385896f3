//! Is the vector tire kernel bound by its dependency chain or by its instruction
//! throughput? Times the kernel on independent inputs back to back (the CPU may overlap
//! calls) against a chain where each call's input depends on the previous output (it
//! may not). Equal times: throughput-bound, so stepping several cars in lock-step would
//! not speed it up. `cargo run --release --example tire_throughput -p vehicle_sim`.

use std::time::Instant;
use vehicle_sim::simd::{detected_simd_level, SimdLevel};
use vehicle_sim::tire::{combined_forces_at, TireParams};

const CALLS: usize = 2_000_000;

fn main() {
    let p = TireParams::default();
    let level = detected_simd_level();
    let inputs: Vec<([f64; 4], [f64; 4], [f64; 4])> = (0..1024)
        .map(|i| {
            let x = i as f64 * 1e-3;
            ([0.01 + 0.01 * x, -0.02, 0.03, 0.01], [0.05, -0.1 + 0.01 * x, 0.02, 0.2], [4000.0, 3500.0, 3000.0, 3900.0])
        })
        .collect();
    let start = Instant::now();
    let mut sum = 0.0;
    for i in 0..CALLS {
        let (k, a, f) = &inputs[i % inputs.len()];
        sum += combined_forces_at(level, &p, k, a, f, 0.5)[0].fx;
    }
    let independent = start.elapsed().as_secs_f64() / CALLS as f64 * 1e9;
    let start = Instant::now();
    let mut carried = 0.0;
    for i in 0..CALLS {
        let (k, a, f) = &inputs[i % inputs.len()];
        // A negligible dependence on the last result serialises the calls.
        let k = [k[0] + carried * 1e-30, k[1], k[2], k[3]];
        carried = combined_forces_at(level, &p, &k, a, f, 0.5)[3].fy;
    }
    let chained = start.elapsed().as_secs_f64() / CALLS as f64 * 1e9;
    let name = if level == SimdLevel::Scalar { "scalar" } else { level.name() };
    println!("{name}: independent {independent:.1} ns/call, chained {chained:.1} ns/call (checksums {sum:.3e} {carried:.3e})");
}
