//! Which pairs a comparison diffs (every pair, every side against a referee, or a list) and
//! the thresholds each pair is held to (for every pair, or for one).

use serde::Serialize;

use super::{CompareError, Result};

/// Which pairs of sides are diffed (sides are numbered from 1 in the order given).
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum PairChoice {
    /// Every pair `i < j`.
    #[default]
    All,
    /// Every other side against this one (`--reference`): the pairs `(r, i)`, and the sides
    /// are ranked by their distance to it.
    Reference(usize),
    /// These pairs, `A-B` as given (`--pairs 1-2,1-3`).
    Listed(Vec<(usize, usize)>),
}

impl PairChoice {
    /// The pairs for `n` sides, in order; an error names a side that does not exist, a side
    /// paired with itself or a pair given twice.
    pub fn pairs(&self, n: usize) -> Result<Vec<(usize, usize)>> {
        let check = |i: usize, what: &str| {
            if (1..=n).contains(&i) {
                Ok(())
            } else {
                Err(CompareError::Invalid(format!(
                    "{what}: there is no side {i} (sides are 1 to {n})"
                )))
            }
        };
        match self {
            PairChoice::All => Ok((1..=n)
                .flat_map(|i| (i + 1..=n).map(move |j| (i, j)))
                .collect()),
            PairChoice::Reference(r) => {
                check(*r, "--reference")?;
                Ok((1..=n).filter(|i| i != r).map(|i| (*r, i)).collect())
            }
            PairChoice::Listed(list) => {
                let mut seen = Vec::new();
                for &(a, b) in list {
                    check(a, &format!("--pairs {a}-{b}"))?;
                    check(b, &format!("--pairs {a}-{b}"))?;
                    if a == b {
                        return Err(CompareError::Invalid(format!(
                            "--pairs {a}-{b}: a side compared with itself"
                        )));
                    }
                    if seen
                        .iter()
                        .any(|&(x, y)| (x, y) == (a, b) || (x, y) == (b, a))
                    {
                        return Err(CompareError::Invalid(format!(
                            "--pairs: {a}-{b} is given twice"
                        )));
                    }
                    seen.push((a, b));
                }
                if seen.is_empty() {
                    return Err(CompareError::Invalid("--pairs: no pair given".into()));
                }
                Ok(seen)
            }
        }
    }

    /// The referee, when there is one.
    pub fn reference(&self) -> Option<usize> {
        match self {
            PairChoice::Reference(r) => Some(*r),
            _ => None,
        }
    }
}

/// Parses a pair `A-B` of 1-based side numbers.
pub fn parse_pair(text: &str) -> Result<(usize, usize)> {
    let bad = || {
        CompareError::Invalid(format!(
            "'{text}' is not a pair of sides: expected A-B with side numbers, e.g. 1-2"
        ))
    };
    let (a, b) = text.trim().split_once('-').ok_or_else(bad)?;
    let a = a.trim().parse::<usize>().map_err(|_| bad())?;
    let b = b.trim().parse::<usize>().map_err(|_| bad())?;
    Ok((a, b))
}

/// Parses `--pairs 1-2,1-3`.
pub fn parse_pairs(text: &str) -> Result<PairChoice> {
    text.split(',')
        .filter(|p| !p.trim().is_empty())
        .map(parse_pair)
        .collect::<Result<Vec<_>>>()
        .map(PairChoice::Listed)
}

/// The limits a pair is held to; `None` checks nothing.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Limits {
    /// Largest RMSE (linear RGB).
    pub max_rmse: Option<f64>,
    /// Most interior pixels beyond the tolerance.
    pub max_interior_pixels: Option<usize>,
    /// Most pixels whose hit/miss state or material differs.
    pub max_flips: Option<usize>,
}

impl Limits {
    /// `true` when no limit is set.
    pub fn is_empty(&self) -> bool {
        self.max_rmse.is_none() && self.max_interior_pixels.is_none() && self.max_flips.is_none()
    }
}

/// A limit for one pair (`--max-rmse 1-3=2e-3`), over the limits for every pair.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PairLimits {
    /// Side A.
    pub a: usize,
    /// Side B.
    pub b: usize,
    /// Its limits (the ones set replace those for every pair).
    pub limits: Limits,
}

/// Pass thresholds: for every compared pair (the three fields), and for single pairs.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct Thresholds {
    /// Largest RMSE (linear RGB) a pair may have.
    pub max_rmse: Option<f64>,
    /// Most interior pixels a pair may have beyond the tolerance.
    pub max_interior_pixels: Option<usize>,
    /// Most flips a pair may have.
    pub max_flips: Option<usize>,
    /// Limits of single pairs, which replace the ones above for that pair.
    pub per_pair: Vec<PairLimits>,
}

impl Thresholds {
    /// The limits of pair `a-b` (in either order).
    pub fn for_pair(&self, a: usize, b: usize) -> Limits {
        let mut l = Limits {
            max_rmse: self.max_rmse,
            max_interior_pixels: self.max_interior_pixels,
            max_flips: self.max_flips,
        };
        for p in self
            .per_pair
            .iter()
            .filter(|p| (p.a, p.b) == (a, b) || (p.a, p.b) == (b, a))
        {
            l.max_rmse = p.limits.max_rmse.or(l.max_rmse);
            l.max_interior_pixels = p.limits.max_interior_pixels.or(l.max_interior_pixels);
            l.max_flips = p.limits.max_flips.or(l.max_flips);
        }
        l
    }

    /// `true` when no threshold at all was given.
    pub fn is_empty(&self) -> bool {
        self.max_rmse.is_none()
            && self.max_interior_pixels.is_none()
            && self.max_flips.is_none()
            && self.per_pair.iter().all(|p| p.limits.is_empty())
    }

    /// Checks that every pair a threshold names is compared.
    pub fn check_pairs(&self, compared: &[(usize, usize)]) -> Result<()> {
        for p in &self.per_pair {
            if !compared
                .iter()
                .any(|&(a, b)| (a, b) == (p.a, p.b) || (a, b) == (p.b, p.a))
            {
                return Err(CompareError::Invalid(format!(
                    "a threshold names the pair {}-{}, which is not compared (pairs: {})",
                    p.a,
                    p.b,
                    compared
                        .iter()
                        .map(|(a, b)| format!("{a}-{b}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                )));
            }
        }
        Ok(())
    }

    /// Adds a threshold given as `X` (every pair) or `A-B=X` (one pair); `set` puts the value
    /// parsed from `X` into a [`Limits`]. `flag` names the option in errors.
    pub fn add(
        &mut self,
        flag: &str,
        text: &str,
        set: &dyn Fn(&mut Limits, &str) -> std::result::Result<(), String>,
    ) -> Result<()> {
        let invalid = |m: String| CompareError::Invalid(format!("{flag} '{text}': {m}"));
        match text.split_once('=') {
            Some((pair, value)) => {
                let (a, b) = parse_pair(pair).map_err(|e| invalid(e.to_string()))?;
                let mut limits = Limits::default();
                set(&mut limits, value.trim()).map_err(invalid)?;
                self.per_pair.push(PairLimits { a, b, limits });
            }
            None => {
                let mut limits = Limits {
                    max_rmse: self.max_rmse,
                    max_interior_pixels: self.max_interior_pixels,
                    max_flips: self.max_flips,
                };
                set(&mut limits, text.trim()).map_err(invalid)?;
                self.max_rmse = limits.max_rmse;
                self.max_interior_pixels = limits.max_interior_pixels;
                self.max_flips = limits.max_flips;
            }
        }
        Ok(())
    }
}

/// Sets `max_rmse` from text: a finite number ≥ 0.
pub fn set_rmse(l: &mut Limits, v: &str) -> std::result::Result<(), String> {
    let x: f64 = v.parse().map_err(|_| format!("'{v}' is not a number"))?;
    if !(x >= 0.0 && x.is_finite()) {
        return Err(format!("--max-rmse must be a finite number ≥ 0, not {x}"));
    }
    l.max_rmse = Some(x);
    Ok(())
}

/// Sets `max_interior_pixels` from text: a whole number.
pub fn set_interior(l: &mut Limits, v: &str) -> std::result::Result<(), String> {
    l.max_interior_pixels = Some(
        v.parse()
            .map_err(|_| format!("'{v}' is not a whole number"))?,
    );
    Ok(())
}

/// Sets `max_flips` from text: a whole number.
pub fn set_flips(l: &mut Limits, v: &str) -> std::result::Result<(), String> {
    l.max_flips = Some(
        v.parse()
            .map_err(|_| format!("'{v}' is not a whole number"))?,
    );
    Ok(())
}
