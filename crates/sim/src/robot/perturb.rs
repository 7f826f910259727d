//! A robot that is not the model ([`Perturbation`]): the model's masses and
//! friction, changed at load or on a copy of the model, and the force
//! sensors' gains, offset, noise and age and the servos' play, applied as
//! the robot steps (the weight, the load on the back and the tilt are
//! `mod.rs`'s applied forces).

use super::*;
use bioloid::Perturbation;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The random streams of a perturbation's seed, one per random part.
enum Draw {
    LinkMasses,
    SensorGains,
    SensorNoise,
}

fn rng(perturb: &Perturbation, draw: Draw) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(perturb.seed);
    rng.set_stream(draw as u64);
    rng
}

/// One part's own factor, uniform in 1 +- `jitter` (exactly 1 at 0).
fn own_factor(rng: &mut ChaCha8Rng, jitter: f64) -> f64 {
    if jitter > 0.0 {
        1.0 + rng.random_range(-jitter..=jitter)
    } else {
        1.0
    }
}

/// Each body's mass factor (the world's first): for the robot's `bodies`
/// the common scale times the body's own draw, for the scene's 1.
pub(super) fn mass_factors(perturb: &Perturbation, nbody: usize, bodies: &[usize]) -> Vec<f64> {
    let mut draws = rng(perturb, Draw::LinkMasses);
    let jitter = perturb.link_mass_jitter;
    let mut factors = vec![1.0; nbody];
    for &body in bodies {
        factors[body] = perturb.mass_scale * own_factor(&mut draws, jitter);
    }
    factors
}

/// Changes `model`'s masses (of the robot's `bodies`) and friction as
/// `perturb` says; nothing when they are the model's own.
pub(super) fn apply_to_model(model: &mut Model, perturb: &Perturbation, bodies: &[usize]) {
    let factors = mass_factors(perturb, model.nbody(), bodies);
    if factors.iter().any(|&f| f != 1.0) {
        model.scale_body_masses(&factors);
    }
    if perturb.friction_scale != 1.0 {
        model.scale_sliding_friction(perturb.friction_scale);
    }
}

/// What of `perturb` lives in the model: the masses (with the seed of
/// their draws when they are drawn) and the friction.
pub(super) fn model_part(perturb: &Perturbation) -> (f64, f64, u64, f64) {
    let seed = if perturb.link_mass_jitter > 0.0 {
        perturb.seed
    } else {
        0
    };
    (
        perturb.mass_scale,
        perturb.link_mass_jitter,
        seed,
        perturb.friction_scale,
    )
}

/// Changes `model`, loaded with `loaded`'s masses and friction, to
/// `wanted`'s (of the robot's `bodies`).
pub(super) fn change_model(
    model: &mut Model,
    loaded: &Perturbation,
    wanted: &Perturbation,
    bodies: &[usize],
) {
    let nbody = model.nbody();
    let (from, to) = (
        mass_factors(loaded, nbody, bodies),
        mass_factors(wanted, nbody, bodies),
    );
    let factors: Vec<f64> = to.iter().zip(&from).map(|(t, f)| t / f).collect();
    if factors.iter().any(|&f| f != 1.0) {
        model.scale_body_masses(&factors);
    }
    if wanted.friction_scale != loaded.friction_scale {
        model.scale_sliding_friction(wanted.friction_scale / loaded.friction_scale);
    }
}

/// The robot's mass as its controller takes it (kg): the model's, before
/// `perturb` scaled the masses of `model` (which has them scaled).
pub(super) fn believed_mass(perturb: &Perturbation, model: &Model, bodies: &[usize]) -> f64 {
    let factors = mass_factors(perturb, model.nbody(), bodies);
    let masses = model.body_mass();
    bodies.iter().map(|&b| masses[b] / factors[b]).sum()
}

/// What a robot does differently as it steps.
#[derive(Clone, Debug)]
pub(super) struct Effects {
    /// Each force sensor's gain.
    gain: [f64; 8],
    offset_n: f64,
    noise_n: f64,
    noise: ChaCha8Rng,
    /// Force samples between a sample and its reading.
    pub(super) latency_steps: usize,
    /// Each servo's play (rad).
    pub(super) backlash_rad: f64,
}

impl Effects {
    /// The effects of `perturb` on a robot whose force samples are
    /// `sample_s` apart.
    pub(super) fn new(perturb: &Perturbation, sample_s: f64) -> Effects {
        let mut effects = Effects {
            gain: [1.0; 8],
            offset_n: 0.0,
            noise_n: 0.0,
            noise: rng(perturb, Draw::SensorNoise),
            latency_steps: 0,
            backlash_rad: 0.0,
        };
        effects.set_live(perturb, sample_s);
        effects
    }

    /// Takes `perturb`'s sensor and servo effects,
    /// force samples `sample_s` apart; true when the sensors' part changed.
    pub(super) fn set_live(&mut self, perturb: &Perturbation, sample_s: f64) -> bool {
        let mut gains = rng(perturb, Draw::SensorGains);
        let gain = [(); 8].map(|()| own_factor(&mut gains, perturb.fsr_gain_jitter));
        let latency_steps = (perturb.sensor_latency_ms / 1000.0 / sample_s).round() as usize;
        self.backlash_rad = perturb.servo_backlash_deg.to_radians();
        let changed = gain != self.gain
            || perturb.fsr_offset_n != self.offset_n
            || perturb.fsr_noise_n != self.noise_n
            || latency_steps != self.latency_steps
            || perturb.fsr_noise_n > 0.0;
        self.gain = gain;
        self.offset_n = perturb.fsr_offset_n;
        self.noise_n = perturb.fsr_noise_n;
        self.noise = rng(perturb, Draw::SensorNoise);
        self.latency_steps = latency_steps;
        changed
    }

    /// True when the sensors read what the physics gives.
    fn exact_sensors(&self) -> bool {
        self.gain == [1.0; 8] && self.offset_n == 0.0 && self.noise_n == 0.0
    }

    /// The sample the sensors give for the physics' forces `raw` (N, never
    /// below zero).
    pub(super) fn sample(&mut self, raw: [f64; 8]) -> [f64; 8] {
        if self.exact_sensors() {
            return raw;
        }
        let mut out = [0.0; 8];
        for ((out, raw), gain) in out.iter_mut().zip(raw).zip(self.gain) {
            let noise = if self.noise_n > 0.0 {
                self.noise_n * standard_normal(&mut self.noise)
            } else {
                0.0
            };
            *out = (raw * gain + self.offset_n + noise).max(0.0);
        }
        out
    }
}

/// A standard normal draw (Box-Muller).
fn standard_normal(rng: &mut ChaCha8Rng) -> f64 {
    let u: f64 = 1.0 - rng.random::<f64>();
    let v: f64 = rng.random();
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}
