//! The gyros' readings divided by their scale factors relative to the array (a calibration
//! from a recording in motion estimates them: [`super::Calibration::scale`]) before the filter
//! (and its fault screen) sees them, so that every gyro reads the array's rate alike.

use super::{Denoiser, FaultEvent, FilterError, Notice, SampleError, Smoother, check_columns, check_sample};
use crate::ConfigError;

/// Checks the gains: one per gyro, each finite and > 0.
fn check_gain(gain: &[f64], width: usize) -> Result<(), ConfigError> {
    if gain.len() != width {
        return Err(ConfigError::invalid("scale", format!("{} scale factors for {width} gyros", gain.len())));
    }
    if let Some(g) = gain.iter().find(|g| !(g.is_finite() && **g > 0.0)) {
        return Err(ConfigError::invalid("scale", format!("a scale factor must be finite and > 0, got {g}")));
    }
    Ok(())
}

/// A causal filter fed each gyro's reading divided by its scale factor.
pub struct Rescaled {
    gain: Vec<f64>,
    inner: Box<dyn Denoiser>,
    buf: Vec<f64>,
}

impl Rescaled {
    /// `inner` fed readings divided by `gain` (one per gyro, finite, > 0).
    pub fn new(gain: Vec<f64>, inner: Box<dyn Denoiser>) -> Result<Self, ConfigError> {
        check_gain(&gain, inner.width())?;
        Ok(Self { buf: vec![0.0; gain.len()], gain, inner })
    }

    /// The filter behind it.
    pub fn inner(&self) -> &dyn Denoiser {
        self.inner.as_ref()
    }
}

impl Denoiser for Rescaled {
    fn width(&self) -> usize {
        self.gain.len()
    }

    fn step(&mut self, z: &[f64]) -> Result<f64, FilterError> {
        check_sample(z, self.gain.len())?;
        for ((b, v), g) in self.buf.iter_mut().zip(z).zip(&self.gain) {
            *b = v / g;
        }
        self.inner.step(&self.buf)
    }

    fn delay(&self) -> usize {
        self.inner.delay()
    }

    fn group_delay(&self) -> f64 {
        self.inner.group_delay()
    }

    fn reset(&mut self) {
        self.inner.reset();
    }

    fn notices(&self) -> Vec<Notice> {
        self.inner.notices()
    }

    fn faults(&self) -> &[FaultEvent] {
        self.inner.faults()
    }
}

/// An offline smoother fed each gyro's readings divided by its scale factor (a copy).
pub struct RescaledSmoother {
    gain: Vec<f64>,
    inner: Box<dyn Smoother>,
}

impl RescaledSmoother {
    /// `inner` fed readings divided by `gain` (one per gyro, finite, > 0).
    pub fn new(gain: Vec<f64>, inner: Box<dyn Smoother>) -> Result<Self, ConfigError> {
        check_gain(&gain, inner.width())?;
        Ok(Self { gain, inner })
    }

    /// The smoother behind it.
    pub fn inner(&self) -> &dyn Smoother {
        self.inner.as_ref()
    }
}

impl Smoother for RescaledSmoother {
    fn width(&self) -> usize {
        self.gain.len()
    }

    fn process_into(&mut self, cols: &[&[f64]], out: &mut [f64]) -> Result<(), SampleError> {
        self.process_observed(cols, out, &mut |_| ())
    }

    fn process_observed(
        &mut self,
        cols: &[&[f64]],
        out: &mut [f64],
        progress: &mut dyn FnMut(usize),
    ) -> Result<(), SampleError> {
        check_columns(cols, self.gain.len(), out.len())?;
        let scaled: Vec<Vec<f64>> =
            cols.iter().zip(&self.gain).map(|(c, g)| c.iter().map(|v| v / g).collect()).collect();
        let view: Vec<&[f64]> = scaled.iter().map(Vec::as_slice).collect();
        self.inner.process_observed(&view, out, progress)
    }

    fn delay(&self) -> usize {
        self.inner.delay()
    }

    fn faults(&self) -> &[FaultEvent] {
        self.inner.faults()
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::Average;
    use crate::fusion::Weights;

    /// Readings divided by their gains: two gyros reading one rate at 1.02x and 0.98x give it
    /// back exactly; a bad gain is refused.
    #[test]
    fn the_readings_are_divided_by_their_gains() {
        let avg = || Box::new(Average::new(Weights::equal(2).expect("valid")));
        let mut f = Rescaled::new(vec![1.02, 0.98], avg()).expect("valid");
        let y = f.step(&[10.2, 9.8]).expect("runs");
        assert!((y - 10.0).abs() < 1e-12, "{y}");
        assert!(Rescaled::new(vec![1.0], avg()).is_err());
        assert!(Rescaled::new(vec![1.0, 0.0], avg()).is_err());
        assert!(Rescaled::new(vec![1.0, f64::NAN], avg()).is_err());
    }
}
