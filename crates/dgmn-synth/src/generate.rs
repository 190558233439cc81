//! Generation of one sample's images in memory (per-thread state).

use dgmn_droplet::render_ideal_into;
use ndarray::Array2;

use crate::SynthError;
use crate::plan::{PlanScene, Planner, SamplePlan};
use crate::render::SampleRenderer;

/// One worker's renderer and image buffers: make one per thread (e.g. with
/// rayon's `map_init`), then [`Generator::generate`] allocates nothing.
#[derive(Debug)]
pub struct Generator {
    renderer: SampleRenderer,
    model: dgmn_degrade::Model,
    noise: Vec<Option<dgmn_degrade::NoiseModel>>,
    sharp: Array2<f32>,
    /// A camera scene's light before the sensor's clip (the degradation's input; the sharp
    /// image is it clipped at 1). Unused for procedural droplets.
    radiance: Array2<f32>,
    /// Whether `radiance` holds the current sample's scene.
    radiance_valid: bool,
    degraded: Array2<f32>,
}

impl Generator {
    /// Plans for `planner`'s image size and largest kernels.
    ///
    /// # Errors
    /// Invalid render options or kernel sizes.
    pub fn new(planner: &Planner) -> Result<Self, SynthError> {
        let c = planner.config();
        let renderer = SampleRenderer::for_planner(planner)?;
        Ok(Generator {
            renderer,
            model: c.model,
            noise: c.centres.iter().map(|c| c.noise).collect(),
            sharp: Array2::zeros((c.size, c.size)),
            radiance: Array2::zeros((c.size, c.size)),
            radiance_valid: false,
            degraded: Array2::zeros((c.size, c.size)),
        })
    }

    /// The padded FFT grid of the renderer.
    pub fn fft_dim(&self) -> (usize, usize) {
        self.renderer.fft_dim()
    }

    /// Render the ideal (sharp) image of `plan`, then its degradation;
    /// returns `(sharp, degraded)`, valid until the next call.
    ///
    /// # Errors
    /// A droplet or parameter set the renderers reject.
    pub fn generate(
        &mut self,
        plan: &SamplePlan,
    ) -> Result<(&Array2<f32>, &Array2<f32>), SynthError> {
        self.render_sharp(plan)?;
        self.render_degraded(plan)?;
        Ok((&self.sharp, &self.degraded))
    }

    /// Only the sharp image (for timing the stages).
    ///
    /// A camera scene is rendered as the light reaching the sensor
    /// ([`dgmn_droplet::SharpScene::render_radiance_into`]): the degradation blurs that light
    /// and the sensor clips after it, as in the camera (a saturated spot keeps its wide clipped
    /// core); the sharp image is the same light clipped at 1.
    ///
    /// # Errors
    /// As [`Generator::generate`].
    pub fn render_sharp(&mut self, plan: &SamplePlan) -> Result<&Array2<f32>, SynthError> {
        self.radiance_valid = false;
        match &plan.scene {
            PlanScene::Droplet(d) => render_ideal_into(d, &mut self.sharp),
            PlanScene::Camera { scene, .. } => {
                scene.render_radiance_into(&mut self.radiance).map(|()| {
                    ndarray::Zip::from(&mut self.sharp)
                        .and(&self.radiance)
                        .for_each(|s, &r| *s = r.min(1.0));
                    self.radiance_valid = true;
                })
            }
        }
        .map_err(|e| SynthError::Generate(format!("sample {}: ideal: {e}", plan.index)))?;
        Ok(&self.sharp)
    }

    /// `(sharp, noise-free degraded)` of `plan`: the blur of the degradation without its noise
    /// (and so without a JPEG texture), valid until the next call. The degraded image of
    /// [`Generator::generate`] is this plus the noise.
    ///
    /// # Errors
    /// As [`Generator::generate`].
    pub fn generate_noise_free(
        &mut self,
        plan: &SamplePlan,
    ) -> Result<(&Array2<f32>, &Array2<f32>), SynthError> {
        self.render_sharp(plan)?;
        let source = if self.radiance_valid {
            self.radiance.view()
        } else {
            self.sharp.view()
        };
        self.renderer
            .render_noise_free(source, &plan.params, self.model, &mut self.degraded)
            .map_err(|e| in_sample(plan.index, e))?;
        Ok((&self.sharp, &self.degraded))
    }

    /// Only the degradation of the current sharp image (for timing the stages).
    ///
    /// # Errors
    /// As [`Generator::generate`].
    pub fn render_degraded(&mut self, plan: &SamplePlan) -> Result<&Array2<f32>, SynthError> {
        let source = if self.radiance_valid {
            self.radiance.view()
        } else {
            self.sharp.view()
        };
        self.renderer
            .render_with_noise(
                source,
                &plan.params,
                self.model,
                self.noise.get(plan.fit).copied().flatten(),
                plan.noise_seed,
                &mut self.degraded,
            )
            .map_err(|e| in_sample(plan.index, e))?;
        Ok(&self.degraded)
    }
}

/// A render error named with its sample.
fn in_sample(index: u64, e: SynthError) -> SynthError {
    match e {
        SynthError::Generate(m) => SynthError::Generate(format!("sample {index}: {m}")),
        other => other,
    }
}
