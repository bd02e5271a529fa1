//! The derived outputs of a plant, each written once: its name, its unit
//! and how it is read from the plant's evaluation at a point. The names,
//! the units and the values in [`Plant::outputs`](crate::Plant::outputs)
//! (and the flexible plant's) all come from one table, so they cannot fall
//! out of order.

use crate::error::ModelError;

/// One derived output of a plant whose evaluation at a point is a `P`.
pub(crate) struct DerivedOutput<P> {
    /// The output's name (MODEL.md section 8).
    pub name: &'static str,
    /// Its SI unit (`-` for a ratio, a flag or an index).
    pub unit: &'static str,
    /// Its value at the point.
    pub value: fn(&P) -> f64,
}

impl<P> std::fmt::Debug for DerivedOutput<P> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} [{}]", self.name, self.unit)
    }
}

impl<P> Clone for DerivedOutput<P> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<P> Copy for DerivedOutput<P> {}

impl<P> DerivedOutput<P> {
    /// A table entry.
    pub const fn new(name: &'static str, unit: &'static str, value: fn(&P) -> f64) -> Self {
        Self { name, unit, value }
    }
}

/// A flag as an output value: 1 when set, else 0.
pub(crate) fn flag(set: bool) -> f64 {
    if set { 1.0 } else { 0.0 }
}

/// The names of a plant's states and outputs and the outputs' SI units:
/// the states in state-vector order, then the outputs (the states first,
/// then the plant's derived outputs), then one unit per output (`-` for
/// ratios, flags and indices).
#[derive(Debug, Clone, Default)]
pub struct SignalNames {
    states: Vec<String>,
    outputs: Vec<String>,
    units: Vec<&'static str>,
}

impl SignalNames {
    /// The states with their units, then the derived outputs. Each state
    /// name must be unique and differ from the derived outputs' names.
    ///
    /// # Errors
    /// [`ModelError::Conflict`] naming the first state that is not.
    pub(crate) fn new<P>(
        states: Vec<String>,
        mut units: Vec<&'static str>,
        derived: &[DerivedOutput<P>],
    ) -> Result<Self, ModelError> {
        let mut seen = std::collections::BTreeSet::new();
        for name in &states {
            if !seen.insert(name.as_str()) || derived.iter().any(|o| o.name == name) {
                return Err(ModelError::Conflict {
                    key: format!("state `{name}`"),
                    reason: "mode names must give unique state names that differ from the output names",
                });
            }
        }
        let mut outputs = states.clone();
        outputs.extend(derived.iter().map(|o| o.name.to_string()));
        units.extend(derived.iter().map(|o| o.unit));
        Ok(Self {
            states,
            outputs,
            units,
        })
    }

    /// Appends an output after the derived ones.
    pub(crate) fn push_output(&mut self, name: String, unit: &'static str) {
        self.outputs.push(name);
        self.units.push(unit);
    }

    /// Checks an output buffer's length.
    pub(crate) fn check_output_buffer(&self, out: &[f64]) -> Result<(), ModelError> {
        if out.len() == self.outputs.len() {
            Ok(())
        } else {
            Err(ModelError::Length {
                what: "output buffer",
                expected: self.outputs.len(),
                got: out.len(),
            })
        }
    }
}

/// A plant's states and outputs by name (MODEL.md section 8), the same for
/// every track kind: what a control loop or an output writer reads.
pub trait NamedSignals {
    /// The names and units.
    fn signal_names(&self) -> &SignalNames;

    /// State names in state-vector order (e.g. `z_w`, `dz_w`, `z_t`,
    /// `dz_t`, `phi`, `dphi`, `i_act`; the flexible track's `w[12]`,
    /// `dz_s[3]`, `i_act[3]`).
    #[must_use]
    fn state_names(&self) -> &[String] {
        &self.signal_names().states
    }

    /// Output names: the states, then the plant's derived outputs (listed
    /// in [`Plant`](crate::Plant) and
    /// [`FlexiblePlant`](crate::flexible::FlexiblePlant)).
    #[must_use]
    fn output_names(&self) -> &[String] {
        &self.signal_names().outputs
    }

    /// The SI unit of each output, in the order of
    /// [`output_names`](Self::output_names) (`-` for ratios, flags and
    /// indices).
    #[must_use]
    fn output_units(&self) -> &[&'static str] {
        &self.signal_names().units
    }

    /// Index of a state by name.
    ///
    /// # Errors
    /// [`ModelError::UnknownName`] listing the states.
    fn state_index(&self, name: &str) -> Result<usize, ModelError> {
        find(self.state_names(), name, "state")
    }

    /// Index of an output by name.
    ///
    /// # Errors
    /// [`ModelError::UnknownName`] listing the outputs.
    fn output_index(&self, name: &str) -> Result<usize, ModelError> {
        find(self.output_names(), name, "output")
    }
}

/// The index of `name` in `names` (a plant's `kind`s: "state", "input" or
/// "output"); the error lists the names (the first 40 of a long list).
pub(crate) fn find(names: &[String], name: &str, kind: &'static str) -> Result<usize, ModelError> {
    names
        .iter()
        .position(|n| n == name)
        .ok_or_else(|| ModelError::UnknownName {
            kind,
            name: name.to_string(),
            known: if names.len() > 40 {
                format!("{}, ... ({} in all)", names[..40].join(", "), names.len())
            } else {
                names.join(", ")
            },
        })
}
