//! What the probe measures: for each builtin, the inputs (chosen on the host, handed to the
//! device bit for bit), the exact value in f64 and the specification's bound.

use std::f64::consts::PI;

use super::model::Source;
use super::spec::{self, Bound};

/// Inputs per measured range.
pub const N: usize = 4096;

/// What the probe kernel computes (`pc.flags` of `shaders/test/builtin_probe.comp`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Op {
    /// sin, cos, software sin, software cos.
    SinCos = 0,
    /// pow, software pow.
    Pow = 1,
    /// exp, exp2.
    Exp = 2,
    /// log, log2.
    Log = 3,
    /// sqrt, inversesqrt.
    Sqrt = 4,
    /// x / y, 1 / y.
    Div = 5,
    /// normalize.
    Normalize = 6,
    /// precise, plain and fma() a * b + c.
    Contract = 7,
    /// subnormal product, subnormal times 1.
    Denormal = 8,
}

/// One result lane of a dispatch: which builtin it is, its exact value and its bound.
pub struct Lane {
    /// Channel of the record's rgba.
    pub channel: usize,
    /// The builtin's name.
    pub builtin: &'static str,
    /// Driver or software.
    pub source: Source,
    /// The requirement in words.
    pub spec: &'static str,
    /// The exact value of this lane at an input.
    pub exact: fn(&[f64; 4]) -> f64,
    /// The bound at an input.
    pub bound: fn(&[f64; 4]) -> Bound,
}

/// One dispatch: an operation over a range of inputs, and the lanes it yields.
pub struct Group {
    /// What the kernel computes.
    pub op: Op,
    /// The inputs in words.
    pub range: &'static str,
    /// The inputs.
    pub inputs: Vec<[f32; 4]>,
    /// The lanes measured.
    pub lanes: Vec<Lane>,
}

/// `n` points evenly spread over `[lo, hi]` (cell centres), as f32.
fn linear(lo: f64, hi: f64) -> impl Iterator<Item = f32> {
    (0..N).map(move |i| (lo + (hi - lo) * (i as f64 + 0.5) / N as f64) as f32)
}

/// `n` points geometrically spread over `[lo, hi]` (lo > 0), as f32.
fn geometric(lo: f64, hi: f64) -> impl Iterator<Item = f32> {
    let (a, b) = (lo.ln(), hi.ln());
    (0..N).map(move |i| (a + (b - a) * (i as f64 + 0.5) / N as f64).exp() as f32)
}

fn one(x: f32) -> [f32; 4] {
    [x, 0.0, 0.0, 0.0]
}

const SIN_SPEC: &str = "abs ≤ 2^-11 in [-π, π]";

fn sin_lanes(software: bool) -> Vec<Lane> {
    let mut lanes = vec![
        Lane {
            channel: 0,
            builtin: "sin",
            source: Source::Driver,
            spec: SIN_SPEC,
            exact: |v| v[0].sin(),
            bound: |v| spec::sin_cos(v[0]),
        },
        Lane {
            channel: 1,
            builtin: "cos",
            source: Source::Driver,
            spec: SIN_SPEC,
            exact: |v| v[0].cos(),
            bound: |v| spec::sin_cos(v[0]),
        },
    ];
    if software {
        lanes.push(Lane {
            channel: 2,
            builtin: "sin",
            source: Source::Software,
            spec: SIN_SPEC,
            exact: |v| v[0].sin(),
            bound: |v| spec::sin_cos(v[0]),
        });
        lanes.push(Lane {
            channel: 3,
            builtin: "cos",
            source: Source::Software,
            spec: SIN_SPEC,
            exact: |v| v[0].cos(),
            bound: |v| spec::sin_cos(v[0]),
        });
    }
    lanes
}

fn pow_group() -> Group {
    // The specular term: base max(dot, 0) in [0, 1], exponent the material's power; results
    // below 2^-100 (which the specular term cannot show) are left out, so that no result is
    // subnormal (a driver may flush those to zero).
    let inputs = linear(0.0, 1.0)
        .enumerate()
        .map(|(i, x)| [x, 1.0 + 2.0 * (i % 64) as f32, 0.0, 0.0])
        .filter(|v| f64::from(v[0]).powf(f64::from(v[1])) >= 2f64.powi(-100))
        .collect();
    let spec = "inherited from exp2(y × log2(x))";
    Group {
        op: Op::Pow,
        range: "x in (0, 1], y in [1, 127], x^y ≥ 2^-100",
        inputs,
        lanes: vec![
            Lane {
                channel: 0,
                builtin: "pow",
                source: Source::Driver,
                spec,
                exact: |v| v[0].powf(v[1]),
                bound: |v| spec::pow(v[0], v[1]),
            },
            Lane {
                channel: 1,
                builtin: "pow",
                source: Source::Software,
                spec,
                exact: |v| v[0].powf(v[1]),
                bound: |v| spec::pow(v[0], v[1]),
            },
        ],
    }
}

fn exp_group(range: &'static str, lo: f64, hi: f64) -> Group {
    let spec = "3 + 2·|x| ULP";
    Group {
        op: Op::Exp,
        range,
        inputs: linear(lo, hi).map(one).collect(),
        lanes: vec![
            Lane {
                channel: 0,
                builtin: "exp",
                source: Source::Driver,
                spec,
                exact: |v| v[0].exp(),
                bound: |v| spec::exp(v[0]),
            },
            Lane {
                channel: 1,
                builtin: "exp2",
                source: Source::Driver,
                spec,
                exact: |v| v[0].exp2(),
                bound: |v| spec::exp(v[0]),
            },
        ],
    }
}

fn log_group(range: &'static str, inputs: Vec<[f32; 4]>) -> Group {
    let spec = "abs < 2^-21 in [0.5, 2], else 3 ULP";
    Group {
        op: Op::Log,
        range,
        inputs,
        lanes: vec![
            Lane {
                channel: 0,
                builtin: "log",
                source: Source::Driver,
                spec,
                exact: |v| v[0].ln(),
                bound: |v| spec::log(v[0]),
            },
            Lane {
                channel: 1,
                builtin: "log2",
                source: Source::Driver,
                spec,
                exact: |v| v[0].log2(),
                bound: |v| spec::log(v[0]),
            },
        ],
    }
}

fn sqrt_group() -> Group {
    Group {
        op: Op::Sqrt,
        range: "[2^-20, 2^20]",
        inputs: geometric(2f64.powi(-20), 2f64.powi(20)).map(one).collect(),
        lanes: vec![
            Lane {
                channel: 0,
                builtin: "sqrt",
                source: Source::Driver,
                spec: "inherited from 1 / inversesqrt(x)",
                exact: |v| v[0].sqrt(),
                bound: |v| spec::sqrt(v[0]),
            },
            Lane {
                channel: 1,
                builtin: "inversesqrt",
                source: Source::Driver,
                spec: "2 ULP",
                exact: |v| 1.0 / v[0].sqrt(),
                bound: |_| spec::inversesqrt(),
            },
        ],
    }
}

fn div_group() -> Group {
    // Divisors of both signs over twenty binades, numerators over [-4, 4].
    let inputs = geometric(2f64.powi(-10), 2f64.powi(10))
        .zip(linear(-4.0, 4.0))
        .enumerate()
        .map(|(i, (y, x))| [x, if i % 2 == 0 { y } else { -y }, 0.0, 0.0])
        .collect();
    let spec = "2.5 ULP for |y| in [2^-126, 2^126]";
    Group {
        op: Op::Div,
        range: "x in [-4, 4], |y| in [2^-10, 2^10]",
        inputs,
        lanes: vec![
            Lane {
                channel: 0,
                builtin: "x / y",
                source: Source::Driver,
                spec,
                exact: |v| v[0] / v[1],
                bound: |v| spec::division(v[1]),
            },
            Lane {
                channel: 1,
                builtin: "1 / y",
                source: Source::Driver,
                spec,
                exact: |v| 1.0 / v[1],
                bound: |v| spec::division(v[1]),
            },
        ],
    }
}

/// A deterministic value in [-1, 1) from an index (SplitMix64's finaliser).
fn hash_unit(i: u64) -> f64 {
    let mut z = i.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

fn normalize_group() -> Group {
    // Directions of every orientation, lengths 2^-8 to 2^8.
    let inputs = (0..N as u64)
        .map(|i| {
            let scale = 2f64.powi((i % 17) as i32 - 8);
            let c = |k: u64| (hash_unit(3 * i + k) * scale) as f32;
            [c(0), c(1), c(2), 0.0]
        })
        .collect();
    let spec = "inherited from x × inversesqrt(dot(x, x))";
    let lane = |channel: usize, exact: fn(&[f64; 4]) -> f64, bound: fn(&[f64; 4]) -> Bound| Lane {
        channel,
        builtin: "normalize",
        source: Source::Driver,
        spec,
        exact,
        bound,
    };
    Group {
        op: Op::Normalize,
        range: "components in [-2^8, 2^8]",
        inputs,
        lanes: vec![
            lane(
                0,
                |v| v[0] / (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt(),
                |v| spec::normalize([v[0], v[1], v[2]], 0),
            ),
            lane(
                1,
                |v| v[1] / (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt(),
                |v| spec::normalize([v[0], v[1], v[2]], 1),
            ),
            lane(
                2,
                |v| v[2] / (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt(),
                |v| spec::normalize([v[0], v[1], v[2]], 2),
            ),
        ],
    }
}

/// Every group of builtin rows, in the order of the table: the trigonometry first.
pub fn groups() -> Vec<Group> {
    vec![
        Group {
            op: Op::SinCos,
            range: "[-π, π]",
            inputs: linear(-PI, PI).map(one).collect(),
            lanes: sin_lanes(true),
        },
        Group {
            op: Op::SinCos,
            range: "[-8π, 8π] (no bound outside [-π, π])",
            inputs: linear(-8.0 * PI, 8.0 * PI).map(one).collect(),
            lanes: sin_lanes(false),
        },
        pow_group(),
        exp_group("[-10, 10]", -10.0, 10.0),
        log_group("[0.5, 2]", linear(0.5, 2.0).map(one).collect()),
        log_group(
            "[2^-20, 2^20]",
            geometric(2f64.powi(-20), 2f64.powi(20)).map(one).collect(),
        ),
        sqrt_group(),
        div_group(),
        normalize_group(),
    ]
}

/// Inputs of the contraction check: `a = 1 + j·2^-12`, `b = 1 + k·2^-13` (k odd), `c = -(1 + u +
/// v)` rounded, so that `a · b` needs more bits than f32 holds and one rounding of `a · b + c`
/// differs from two; only inputs where they differ are kept.
pub fn contraction_inputs() -> Vec<[f32; 4]> {
    let mut out = Vec::new();
    for j in 1..=64u32 {
        for k in (1..=127u32).step_by(2) {
            let a = 1.0 + j as f32 * 2f32.powi(-12);
            let b = 1.0 + k as f32 * 2f32.powi(-13);
            let c = -(a + b - 1.0);
            if a.mul_add(b, c) != a * b + c {
                out.push([a, b, c, 0.0]);
            }
        }
    }
    out
}

/// Inputs of the subnormal check: `x = k · 2^-140` (subnormal), `y = 0.75`.
pub fn denormal_inputs() -> Vec<[f32; 4]> {
    (1..=1024u32)
        .map(|k| [k as f32 * 2f32.powi(-140), 0.75, 0.0, 0.0])
        .collect()
}
