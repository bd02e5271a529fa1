//! Integrator configuration: tolerances, step limits and budgets.

use serde::{Deserialize, Serialize};

use crate::OdeError;

/// Absolute tolerance: one value for every component, or one per component.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum AbsTol {
    /// The same absolute tolerance for every component (units of the state).
    Scalar(f64),
    /// One absolute tolerance per state component; its length must be `n`.
    PerComponent(Vec<f64>),
}

impl AbsTol {
    /// The absolute tolerance of component `i`.
    #[must_use]
    #[inline]
    pub fn get(&self, i: usize) -> f64 {
        match self {
            Self::Scalar(a) => *a,
            Self::PerComponent(v) => v[i],
        }
    }
}

/// How an integrator is configured. Adaptive methods read the tolerances and
/// step limits; fixed-step methods read [`fixed_step`](Self::fixed_step).
///
/// Build it from [`Options::default`] and the `with_*` setters; it is checked
/// against the system when the integrator is initialised
/// ([`Options::validate`]).
///
/// ```
/// use railwear_ode::{AbsTol, Options};
/// let options = Options::default()
///     .with_rtol(1e-8)
///     .with_atol(AbsTol::PerComponent(vec![1e-10, 1e-7]))
///     .with_max_step(1e-3);
/// assert!(options.validate(2).is_ok());
/// ```
///
/// Deserialising refuses unknown fields, so a misspelt option in a
/// configuration file is an error instead of a silent default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct Options {
    /// Relative tolerance (dimensionless, > 0; default 1e-6).
    pub rtol: f64,
    /// Absolute tolerance (units of the state, > 0; default 1e-9 for every component).
    pub atol: AbsTol,
    /// First step size \[s\]; `None` lets the method choose (default `None`).
    pub initial_step: Option<f64>,
    /// Smallest step \[s\] an adaptive method may take before it fails (>= 0; default 0).
    pub min_step: f64,
    /// Largest step \[s\] (> 0; default infinity).
    pub max_step: f64,
    /// Step budget: the most steps (accepted plus rejected) since
    /// initialisation before the integration fails with
    /// [`OdeError::StepBudgetExceeded`] (default 10 000 000).
    pub max_steps: u64,
    /// Fixed step size \[s\]. RK4 requires it; implicit Euler and
    /// Dormand-Prince take fixed steps (no error control) when it is set and
    /// adapt when it is `None` (default); CVODE ignores it.
    pub fixed_step: Option<f64>,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            rtol: 1e-6,
            atol: AbsTol::Scalar(1e-9),
            initial_step: None,
            min_step: 0.0,
            max_step: f64::INFINITY,
            max_steps: 10_000_000,
            fixed_step: None,
        }
    }
}

impl Options {
    /// Sets [`rtol`](Self::rtol).
    #[must_use]
    pub fn with_rtol(mut self, rtol: f64) -> Self {
        self.rtol = rtol;
        self
    }
    /// Sets [`atol`](Self::atol).
    #[must_use]
    pub fn with_atol(mut self, atol: AbsTol) -> Self {
        self.atol = atol;
        self
    }
    /// Sets both tolerances, the absolute one as a scalar.
    #[must_use]
    pub fn with_tolerances(mut self, rtol: f64, atol: f64) -> Self {
        self.rtol = rtol;
        self.atol = AbsTol::Scalar(atol);
        self
    }
    /// Sets [`initial_step`](Self::initial_step).
    #[must_use]
    pub fn with_initial_step(mut self, h: f64) -> Self {
        self.initial_step = Some(h);
        self
    }
    /// Sets [`min_step`](Self::min_step).
    #[must_use]
    pub fn with_min_step(mut self, h: f64) -> Self {
        self.min_step = h;
        self
    }
    /// Sets [`max_step`](Self::max_step).
    #[must_use]
    pub fn with_max_step(mut self, h: f64) -> Self {
        self.max_step = h;
        self
    }
    /// Sets [`max_steps`](Self::max_steps).
    #[must_use]
    pub fn with_max_steps(mut self, n: u64) -> Self {
        self.max_steps = n;
        self
    }
    /// Sets [`fixed_step`](Self::fixed_step).
    #[must_use]
    pub fn with_fixed_step(mut self, h: f64) -> Self {
        self.fixed_step = Some(h);
        self
    }

    /// Checks every field for a system of dimension `n`.
    ///
    /// # Errors
    /// [`OdeError::InvalidOption`] naming the field, its value and the valid
    /// range; [`OdeError::AtolLength`] for a per-component tolerance of the
    /// wrong length.
    pub fn validate(&self, n: usize) -> Result<(), OdeError> {
        let positive = |name: &'static str, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(OdeError::InvalidOption {
                    name,
                    value,
                    valid: "a finite number > 0",
                })
            }
        };
        positive("rtol", self.rtol)?;
        match &self.atol {
            AbsTol::Scalar(a) => positive("atol", *a)?,
            AbsTol::PerComponent(v) => {
                if v.len() != n {
                    return Err(OdeError::AtolLength {
                        expected: n,
                        got: v.len(),
                    });
                }
                for a in v {
                    positive("atol", *a)?;
                }
            }
        }
        if let Some(h) = self.initial_step {
            positive("initial_step", h)?;
        }
        if let Some(h) = self.fixed_step {
            positive("fixed_step", h)?;
        }
        if !(self.min_step.is_finite() && self.min_step >= 0.0) {
            return Err(OdeError::InvalidOption {
                name: "min_step",
                value: self.min_step,
                valid: "a finite number >= 0",
            });
        }
        if self.max_step.is_nan() || self.max_step <= 0.0 {
            return Err(OdeError::InvalidOption {
                name: "max_step",
                value: self.max_step,
                valid: "a number > 0 (infinity allowed)",
            });
        }
        if self.min_step > self.max_step {
            return Err(OdeError::InvalidOption {
                name: "min_step",
                value: self.min_step,
                valid: "at most max_step",
            });
        }
        if self.max_steps == 0 {
            return Err(OdeError::InvalidOption {
                name: "max_steps",
                value: 0.0,
                valid: "an integer >= 1",
            });
        }
        Ok(())
    }

    /// Fills `weights[i] = 1 / (rtol |y_i| + atol_i)`, the error weights of the
    /// weighted RMS norm that every adaptive method here measures errors in.
    #[inline]
    pub fn error_weights(&self, y: &[f64], weights: &mut [f64]) {
        match &self.atol {
            AbsTol::Scalar(a) => {
                for (w, yi) in weights.iter_mut().zip(y) {
                    *w = 1.0 / (self.rtol * yi.abs() + a);
                }
            }
            AbsTol::PerComponent(v) => {
                for ((w, yi), a) in weights.iter_mut().zip(y).zip(v) {
                    *w = 1.0 / (self.rtol * yi.abs() + a);
                }
            }
        }
    }
}

/// Weighted root-mean-square norm `sqrt(mean((v_i w_i)^2))`.
#[must_use]
#[inline]
pub fn wrms_norm(v: &[f64], weights: &[f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let sum: f64 = v
        .iter()
        .zip(weights)
        .map(|(vi, wi)| (vi * wi) * (vi * wi))
        .sum();
    (sum / v.len() as f64).sqrt()
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// A misspelt field (`rtoll`) is refused, naming it, rather than being
    /// dropped while `rtol` silently keeps its default.
    #[test]
    fn misspelt_option_is_refused_when_deserialising() {
        // A finite maximum step: JSON has no infinity (the default writes as null).
        let options = Options::default().with_rtol(1e-8).with_max_step(1.0);
        let good = serde_json::to_string(&options).unwrap();
        let back: Options = serde_json::from_str(&good).unwrap();
        assert_eq!(back.rtol, 1e-8);
        let bad = good.replacen("\"rtol\"", "\"rtoll\"", 1);
        let err = serde_json::from_str::<Options>(&bad).unwrap_err();
        assert!(err.to_string().contains("rtoll"), "{err}");
    }
}
