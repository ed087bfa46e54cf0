//! Reproducible draws: the value of parameter `p` in draw `d` depends only
//! on `(seed, d, p)`.
//!
//! The generator is ChaCha20 (RFC 8439's block function with a 64-bit block
//! counter and a 64-bit stream id; the `chacha20` crate of RustCrypto,
//! `ChaCha20Rng`), which is specified bit for bit, unlike `rand::StdRng`,
//! whose algorithm may change between versions. Its 256-bit key is the seed
//! `S` as 8 little-endian bytes followed by 24 zero bytes; each draw index
//! `d` is its own stream (`set_stream(d)`), and parameter `p` reads that
//! stream from 32-bit word `p * 2^40` on. A parameter's draws so change
//! neither with the others' (a rejection sampler consuming more numbers, a
//! parameter added after it) nor with the order, chunking or machine the
//! cases run on. The numbers become values through `rand` (uniform: the top
//! 53 bits of a 64-bit word times 2^-53) and `rand_distr` (`Normal`,
//! `LogNormal`: the ziggurat method), whose versions Cargo.lock pins: the
//! values of a given dasfa version (sweep.json's `dasfa_version`) are the
//! same on every machine.

use chacha20::ChaCha20Rng;
use rand::distr::Distribution as _;
use rand::{RngExt, SeedableRng};
use rand_distr::{LogNormal, Normal};

use super::spec::Distribution;

/// Most normal samples the truncated-normal rejection sampler tries before
/// giving up (the spec check keeps the interval within 5 std of the mean,
/// where the acceptance is at least about 3e-7 per try only for a vanishing
/// interval; any interval of practical width accepts far sooner).
const MAX_TRIES: usize = 10_000_000;

/// The generator of parameter `p` in draw `d`.
pub fn rng(seed: u64, d: u64, p: usize) -> ChaCha20Rng {
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    let mut r = ChaCha20Rng::from_seed(key);
    r.set_stream(d);
    r.set_word_pos((p as u128) << 40);
    r
}

/// Draw `d` of `dist` for parameter `p` under `seed`.
pub fn draw(dist: &Distribution, seed: u64, d: u64, p: usize) -> Result<f64, String> {
    let mut r = rng(seed, d, p);
    Ok(match dist {
        Distribution::Uniform(u) => {
            let x: f64 = r.random();
            u.low + (u.high - u.low) * x
        }
        Distribution::Normal(n) => Normal::new(n.mean, n.std)
            .map_err(|e| e.to_string())?
            .sample(&mut r),
        Distribution::Lognormal(l) => LogNormal::new(l.median.ln(), l.factor.ln())
            .map_err(|e| e.to_string())?
            .sample(&mut r),
        Distribution::TruncatedNormal(t) => {
            let n = Normal::new(t.mean, t.std).map_err(|e| e.to_string())?;
            let mut out = None;
            for _ in 0..MAX_TRIES {
                let x = n.sample(&mut r);
                if (t.low..=t.high).contains(&x) {
                    out = Some(x);
                    break;
                }
            }
            out.ok_or_else(|| {
                format!(
                    "truncated_normal: no draw in [{}, {}] after {MAX_TRIES} tries",
                    t.low, t.high
                )
            })?
        }
        Distribution::Values(v) => v[(d % v.len() as u64) as usize],
    })
}
