//! Env-steps per second of `BatchSim` with the benchmark defaults (1 ms sub-step, 50
//! per step) under uniformly random actions (so episodes end and autoreset as in RL
//! exploration), measured honestly on a machine that may be shared:
//!
//! - the cases run interleaved, in rounds (each round in a rotated order), and each is
//!   reported as the median over rounds with its min and max, so a burst of load on
//!   the machine spreads over all cases instead of biasing one;
//! - the A/B cases (the tire model's scalar reference and the detected SIMD level, at
//!   256 envs on 1 and 2 threads) give their ratio per round, and the median of those
//!   ratios is the speed-up;
//! - every measurement records the machine's contention: the CPU the other processes
//!   used (from `/proc/stat`, minus our own threads' run time) and the time our
//!   threads waited for a core (`/proc/self/task/*/schedstat`), and also reports the
//!   rate per second of our threads' own CPU time, which contention disturbs less;
//! - beside the 2-thread case, two independent processes of half the envs on one
//!   thread each (same total work) show what the synchronous 2-thread step costs.
//!
//! `cargo bench -p vehicle_sim --bench throughput [-- --ab] [--rounds R]
//! [--seconds S] [--json PATH]`; `--ab` runs only the 256-env cases. Targets on a
//! quiet 2-core machine, 256 envs: ≥ 51,000 on 1 thread (1.6 times the scalar tire
//! path), ≥ 95,000 on 2.

use rand::{Rng, SeedableRng};
use std::io::{BufRead, BufReader, Write};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use vehicle_sim::simd::{detected_simd_level, set_simd_level, SimdLevel};
use vehicle_sim::{BatchSim, SimConfig, StepBuffers};

/// `/proc/stat` counts in USER_HZ, which Linux fixes at 100 on every architecture.
const TICKS_PER_S: f64 = 100.0;

/// One benchmark configuration.
#[derive(Clone, Copy, Debug)]
struct Case {
    num_envs: usize,
    threads: usize,
    level: SimdLevel,
    /// 1: one process; 2: two processes of `num_envs / 2` envs on one thread each.
    processes: usize,
}

impl Case {
    fn label(&self) -> String {
        let layout = if self.processes == 1 {
            format!("{} thread{}", self.threads, if self.threads == 1 { "" } else { "s" })
        } else {
            format!("{} processes x 1 thread", self.processes)
        };
        format!("{:>5} envs, {layout}, {}", self.num_envs, self.level.name())
    }
}

/// One timed run and the contention around it.
#[derive(Clone, Copy, Debug, Default)]
struct Sample {
    rate: f64,
    /// Env-steps per second of our threads' own run time: the per-core speed, less
    /// sensitive than `rate` to time lost waiting for a core.
    cpu_rate: f64,
    /// Cores' worth of CPU used by other processes during the run.
    other_cpu: f64,
    /// Share of the run our threads spent runnable but waiting for a core, per thread.
    wait_share: f64,
}

/// Busy and total ticks of all CPUs so far.
fn cpu_ticks() -> (u64, u64) {
    let stat = std::fs::read_to_string("/proc/stat").unwrap_or_default();
    let fields: Vec<u64> =
        stat.lines().next().unwrap_or("").split_whitespace().skip(1).filter_map(|f| f.parse().ok()).collect();
    let idle = fields.get(3).copied().unwrap_or(0) + fields.get(4).copied().unwrap_or(0);
    // user nice system idle iowait irq softirq steal (guest time is inside user).
    let total: u64 = fields.iter().take(8).sum();
    (total - idle, total)
}

/// (run, wait) nanoseconds per thread of this process, by thread id.
fn thread_times() -> Vec<(u64, u64, u64)> {
    let Ok(dir) = std::fs::read_dir("/proc/self/task") else { return Vec::new() };
    dir.filter_map(|e| {
        let e = e.ok()?;
        let tid: u64 = e.file_name().to_str()?.parse().ok()?;
        let text = std::fs::read_to_string(e.path().join("schedstat")).ok()?;
        let mut f = text.split_whitespace().map(|x| x.parse::<u64>().unwrap_or(0));
        Some((tid, f.next()?, f.next()?))
    })
    .collect()
}

/// Contention probe: snapshot at the start, [`Probe::finish`] at the end.
struct Probe {
    start: Instant,
    ticks: (u64, u64),
    threads: Vec<(u64, u64, u64)>,
}

impl Probe {
    fn start() -> Self {
        Self { start: Instant::now(), ticks: cpu_ticks(), threads: thread_times() }
    }

    /// (seconds, busy CPU seconds of the machine, our run seconds, our wait seconds).
    fn finish(&self) -> (f64, f64, f64, f64) {
        let elapsed = self.start.elapsed().as_secs_f64();
        let ticks = cpu_ticks();
        let (mut run, mut wait) = (0u64, 0u64);
        for (tid, r, w) in thread_times() {
            if let Some(&(_, r0, w0)) = self.threads.iter().find(|t| t.0 == tid) {
                run += r.saturating_sub(r0);
                wait += w.saturating_sub(w0);
            }
        }
        let busy = (ticks.0 - self.ticks.0) as f64 / TICKS_PER_S;
        (elapsed, busy, run as f64 * 1e-9, wait as f64 * 1e-9)
    }
}

/// A warmed-up batch and its action sets.
struct Workload {
    sim: BatchSim,
    buffers: StepBuffers,
    actions: Vec<Vec<f32>>,
}

impl Workload {
    fn new(num_envs: usize, threads: usize) -> Self {
        let sim =
            BatchSim::new(num_envs, 0, SimConfig::default()).and_then(|s| s.with_threads(threads)).expect("valid");
        let buffers = StepBuffers::new(num_envs, sim.observation_size());
        let mut rng = rand_pcg::Pcg64::seed_from_u64(1);
        let actions = (0..64).map(|_| (0..num_envs * 2).map(|_| rng.random_range(-1.0..=1.0)).collect()).collect();
        let mut w = Self { sim, buffers, actions };
        // Warm up the pool and caches.
        for i in 0..4 {
            w.step(i);
        }
        w
    }

    fn step(&mut self, i: usize) {
        let a = &self.actions[i % self.actions.len()];
        self.sim.step(a, &mut self.buffers.outputs()).expect("step");
    }

    /// Env-steps/s over `budget`, and our threads' (run, wait) seconds.
    fn run(&mut self, budget: Duration) -> (f64, f64, f64, f64, f64) {
        let probe = Probe::start();
        let mut steps = 0usize;
        while probe.start.elapsed() < budget || steps < 8 {
            self.step(steps);
            steps += 1;
        }
        let (elapsed, busy, run, wait) = probe.finish();
        ((steps * self.sim.num_envs()) as f64 / elapsed, elapsed, busy, run, wait)
    }
}

fn measure(case: Case, budget: Duration) -> Sample {
    set_simd_level(case.level);
    if case.processes > 1 {
        return measure_processes(case, budget);
    }
    let mut w = Workload::new(case.num_envs, case.threads);
    let (rate, elapsed, busy, run, wait) = w.run(budget);
    Sample {
        rate,
        cpu_rate: rate * elapsed / run,
        other_cpu: ((busy - run) / elapsed).max(0.0),
        wait_share: wait / (elapsed * case.threads as f64),
    }
}

/// Two (or more) child processes of this benchmark, started together.
fn measure_processes(case: Case, budget: Duration) -> Sample {
    let exe = std::env::current_exe().expect("own path");
    let envs = (case.num_envs / case.processes).to_string();
    let mut children: Vec<_> = (0..case.processes)
        .map(|_| {
            Command::new(&exe)
                .args(["--child", &envs, case.level.name(), &budget.as_secs_f64().to_string()])
                .stdin(Stdio::piped())
                .stdout(Stdio::piped())
                .spawn()
                .expect("spawn child")
        })
        .collect();
    let mut outputs: Vec<_> = children.iter_mut().map(|c| BufReader::new(c.stdout.take().expect("piped"))).collect();
    let mut line = String::new();
    for out in &mut outputs {
        line.clear();
        out.read_line(&mut line).expect("child ready");
    }
    let probe = Probe::start();
    for c in &mut children {
        c.stdin.take().expect("piped").write_all(b"go\n").expect("start child");
    }
    let results: Vec<[f64; 4]> = outputs
        .iter_mut()
        .map(|out| {
            line.clear();
            out.read_line(&mut line).expect("child result");
            let v: Vec<f64> = line.split_whitespace().filter_map(|x| x.parse().ok()).collect();
            [v[0], v[1], v[2], v[3]]
        })
        .collect();
    let (elapsed, busy, _, _) = probe.finish();
    for mut c in children {
        c.wait().expect("child exit");
    }
    let run: f64 = results.iter().map(|r| r[2]).sum();
    let wait: f64 = results.iter().map(|r| r[3] / r[1]).sum();
    let steps: f64 = results.iter().map(|r| r[0] * r[1]).sum();
    Sample {
        rate: results.iter().map(|r| r[0]).sum(),
        cpu_rate: steps / run,
        other_cpu: ((busy - run) / elapsed).max(0.0),
        wait_share: wait / case.processes as f64,
    }
}

/// Child mode: build and warm up, say so, wait for "go", run, print
/// "rate elapsed run wait".
fn child(args: &[String]) {
    let num_envs: usize = args[0].parse().expect("envs");
    set_simd_level(SimdLevel::from_name(&args[1]).expect("level"));
    let budget = Duration::from_secs_f64(args[2].parse().expect("seconds"));
    let mut w = Workload::new(num_envs, 1);
    println!("ready");
    let mut go = String::new();
    std::io::stdin().read_line(&mut go).expect("go");
    let (rate, elapsed, _, run, wait) = w.run(budget);
    println!("{rate} {elapsed} {run} {wait}");
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

fn stats_json(v: &[f64]) -> String {
    let (lo, hi) = v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
    format!("{{\"median\": {:.4}, \"min\": {lo:.4}, \"max\": {hi:.4}}}", median(v))
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--child") {
        return child(&args[i + 1..]);
    }
    let flag = |name: &str| args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).cloned();
    let seconds: f64 = flag("--seconds").and_then(|s| s.parse().ok()).unwrap_or(1.0);
    let rounds: usize = flag("--rounds").and_then(|s| s.parse().ok()).unwrap_or(5);
    let budget = Duration::from_secs_f64(seconds);
    let best = detected_simd_level();
    let one = |num_envs, threads, level| Case { num_envs, threads, level, processes: 1 };
    let mut cases = vec![one(256, 1, SimdLevel::Scalar), one(256, 1, best)];
    cases.dedup_by_key(|c| c.level);
    let ab = cases.len();
    cases.push(one(256, 2, SimdLevel::Scalar));
    cases.push(one(256, 2, best));
    cases.push(Case { num_envs: 256, threads: 1, level: best, processes: 2 });
    if !args.iter().any(|a| a == "--ab") {
        for num_envs in [1, 64, 1024] {
            for threads in [1, 2] {
                cases.push(one(num_envs, threads, best));
            }
        }
    }
    let mut samples = vec![Vec::new(); cases.len()];
    eprintln!("{} cases x {rounds} rounds x {seconds} s, SIMD level {}", cases.len(), best.name());
    for round in 0..rounds {
        for k in 0..cases.len() {
            let i = (k + round) % cases.len();
            samples[i].push(measure(cases[i], budget));
        }
        eprintln!("round {}/{rounds} done", round + 1);
    }
    set_simd_level(best);

    println!(
        "{:<42} {:>9} {:>9} {:>9} {:>9} {:>10} {:>9}",
        "case", "median/s", "min", "max", "per CPU s", "other CPU", "our wait"
    );
    let mut rows = Vec::new();
    let mut all = Vec::new();
    for (case, s) in cases.iter().zip(&samples) {
        let rate: Vec<f64> = s.iter().map(|x| x.rate).collect();
        let other: Vec<f64> = s.iter().map(|x| x.other_cpu).collect();
        let wait: Vec<f64> = s.iter().map(|x| x.wait_share).collect();
        let cpu_rate: Vec<f64> = s.iter().map(|x| x.cpu_rate).collect();
        let (lo, hi) = rate.iter().fold((f64::INFINITY, 0f64), |(a, b), &x| (a.min(x), b.max(x)));
        println!(
            "{:<42} {:>9.0} {lo:>9.0} {hi:>9.0} {:>9.0} {:>9.2}c {:>8.1}%",
            case.label(),
            median(&rate),
            median(&cpu_rate),
            median(&other),
            100.0 * median(&wait)
        );
        let fields = format!(
            "\"num_envs\": {}, \"threads\": {}, \"processes\": {}, \"simd\": \"{}\", \"env_steps_per_s\": {:.1}",
            case.num_envs,
            case.threads,
            case.processes,
            case.level.name(),
            median(&rate)
        );
        if case.processes == 1 && case.level == best {
            rows.push(format!("{{{fields}}}"));
        }
        all.push(format!(
            "{{{fields}, \"rate\": {}, \"per_cpu_second\": {}, \"other_cpu_cores\": {}, \"sched_wait_share\": {}, \"rounds\": [{}]}}",
            stats_json(&rate),
            stats_json(&cpu_rate),
            stats_json(&other),
            stats_json(&wait),
            rate.iter().map(|r| format!("{r:.1}")).collect::<Vec<_>>().join(", ")
        ));
    }
    // Paired ratios, round by round: the two cases ran minutes apart at most.
    let ratio = |a: usize, b: usize, f: fn(&Sample) -> f64| -> Vec<f64> {
        samples[a].iter().zip(&samples[b]).map(|(x, y)| f(x) / f(y)).collect()
    };
    let mut ratios = Vec::new();
    let pairs = [
        (ab - 1, 0, "simd_over_scalar_1_thread"),
        (ab + 1, ab, "simd_over_scalar_2_threads"),
        (ab + 1, ab + 2, "two_threads_over_two_processes"),
    ];
    for (a, b, name) in pairs {
        let (wall, cpu) = (ratio(a, b, |s| s.rate), ratio(a, b, |s| s.cpu_rate));
        let rounded: Vec<f64> = wall.iter().map(|x| (x * 1000.0).round() / 1000.0).collect();
        println!("{name}: median {:.3} (rounds {rounded:?}), per CPU second {:.3}", median(&wall), median(&cpu));
        ratios.push(format!(
            "\"{name}\": {{\"wall\": {}, \"per_cpu_second\": {}}}",
            stats_json(&wall),
            stats_json(&cpu)
        ));
    }
    if let Some(path) = flag("--json") {
        let cpus = std::thread::available_parallelism().map_or(0, |n| n.get());
        let text = format!(
            "{{\"sim\": [{}],\n \"cases\": [\n  {}\n ],\n \"ratios\": {{{}}},\n \"machine\": {{\"cpus\": {cpus}, \"simd_detected\": \"{}\"}},\n \"rounds\": {rounds}, \"seconds_per_case\": {seconds}}}\n",
            rows.join(", "),
            all.join(",\n  "),
            ratios.join(", "),
            best.name()
        );
        let tmp = format!("{path}.tmp");
        std::fs::write(&tmp, text).expect("write json");
        std::fs::rename(&tmp, &path).expect("rename json");
    }
}
