//! Driving an integrator through a list of output times.

use crate::{Integrator, OdeError, OdeSystem};

/// Integrates from the integrator's current time through every time in
/// `output_times` (finite, non-decreasing, none before the current time) and
/// calls `observer(t, y)` at each of them, in order.
///
/// Methods with their own dense output ([`IntegratorCore::has_dense_output`](crate::IntegratorCore::has_dense_output))
/// step freely and interpolate, so the outputs do not disturb the step
/// sequence; the others land on each output time. The integrator ends at the
/// last output time (with dense output: at the end of the step that covered
/// it, which is never past the next stop time).
///
/// # Errors
/// [`OdeError::OutputTimesNotIncreasing`], any integrator failure (converted
/// into `E`), or the observer's own error, which stops the integration.
pub fn solve<S, I, E, F>(
    integrator: &mut I,
    system: &S,
    output_times: &[f64],
    mut observer: F,
) -> Result<(), E>
where
    S: OdeSystem + ?Sized,
    I: Integrator<S> + ?Sized,
    E: From<OdeError>,
    F: FnMut(f64, &[f64]) -> Result<(), E>,
{
    let t0 = integrator.time();
    for (index, &value) in output_times.iter().enumerate() {
        let previous = if index == 0 {
            t0
        } else {
            output_times[index - 1]
        };
        if !value.is_finite() || value < previous {
            return Err(OdeError::OutputTimesNotIncreasing { index, value }.into());
        }
    }
    let Some(&t_final) = output_times.last() else {
        return Ok(());
    };
    let mut y = vec![0.0; integrator.state().len()];
    let dense = integrator.has_dense_output();
    for &t_out in output_times {
        if dense {
            // Step (towards the final time) until the last step covers t_out.
            while integrator.time() < t_out {
                integrator.step(system, t_final)?;
            }
            if integrator.time() == t_out {
                observer(t_out, integrator.state())?;
            } else {
                integrator.interpolate(t_out, &mut y)?;
                observer(t_out, &y)?;
            }
        } else {
            integrator.advance_to(system, t_out)?;
            observer(t_out, integrator.state())?;
        }
    }
    Ok(())
}

/// [`solve`] collecting the states at `output_times`, one `Vec` per time.
///
/// # Errors
/// As [`solve`].
pub fn solve_at<S, I>(
    integrator: &mut I,
    system: &S,
    output_times: &[f64],
) -> Result<Vec<Vec<f64>>, OdeError>
where
    S: OdeSystem + ?Sized,
    I: Integrator<S> + ?Sized,
{
    let mut states = Vec::with_capacity(output_times.len());
    solve(integrator, system, output_times, |_, y| {
        states.push(y.to_vec());
        Ok::<(), OdeError>(())
    })?;
    Ok(states)
}
