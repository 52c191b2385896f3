//! Per-env random streams. Env i of a batch seeded with s draws from a PCG64 stream
//! determined by (s, i) alone, so its episodes do not depend on the batch size, the
//! other envs or the thread count.

use rand_pcg::Pcg64;

/// SplitMix64 finaliser: decorrelates nearby seeds.
fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The RNG of env `index` under `seed`: state hashed from both, stream from the index.
pub fn env_rng(seed: u64, index: u64) -> Pcg64 {
    let hi = splitmix64(seed ^ splitmix64(index));
    let lo = splitmix64(hi ^ 0x5851_f42d_4c95_7f2d);
    Pcg64::new(((hi as u128) << 64) | lo as u128, index as u128)
}
