//! The crushing layer: each particle's strength, the periodic breakage pass, and the
//! breakage log. It sees particles and contacts only through [`Crushable`], so it runs
//! unchanged on any solver variant.

use super::criterion::Criterion;
use super::early_pass::EarlyPass;
use super::mechanism::Mechanism;
use crate::contacts::ContactSource;
use crate::equilibrium::unbalanced_force_ratio;
use crate::math::{Matrix, Vector};
use crate::particles::{MaterialId, ParticleStore};
use crate::strength::StrengthModel;
use crate::stress::{particle_stresses, Lever, PrincipalStress};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// What the crushing layer needs from a solver: its particles, its contacts, its clock,
/// and a way to swap broken particles for fragments.
pub trait Crushable: ContactSource {
    /// The particles.
    fn particle_store(&self) -> &ParticleStore;
    /// Simulated time (s).
    fn sim_time(&self) -> f64;
    /// Gravity on the particles (m/s²): what the contacts of a static packing balance,
    /// read by [`EarlyPass`]'s unbalanced-force ratio.
    fn gravity(&self) -> Vector;
    /// Removes each broken particle and inserts its fragments; returns the new ids of
    /// each breakage's fragments, in order.
    fn apply_breakages(&mut self, breakages: &[Breakage]) -> Vec<Vec<u64>>;
}

/// Settings of the breakage pass.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BreakageConfig {
    /// The stress measure compared with strength.
    pub criterion: Criterion,
    /// Fragment count and arrangement.
    pub mechanism: Mechanism,
    /// Simulated time between passes (s); the paper used 0.003 s. With
    /// [`Self::early_pass`], the longest time between passes.
    pub interval: f64,
    /// Run a pass before `interval` is over once the packing is static; `None`
    /// (default) runs every pass after exactly `interval`, as the paper does.
    #[serde(default)]
    pub early_pass: Option<EarlyPass>,
    /// Largest overlap with a sibling, as a fraction of the fragment's radius, at which
    /// a fragment is tested for breakage; `None` (default) tests every particle, as the
    /// paper does. The paper places fragments overlapping inside their parent (1.48
    /// fragment radii for two) and lets a breakage interval pass "to allow the
    /// artificially induced energy to dissipate" (its section on the breakage
    /// mechanism). Where neighbours jam the fragments, that overlap never relaxes and
    /// their stress is the placement's, not the skeleton's. With a fraction f, a
    /// fragment still overlapping a sibling by more than f r is not tested until it has
    /// been released; a pass that holds fragments and breaks none still counts as
    /// breaking nothing, so a level can settle with fragments held. In the runaway
    /// cascade of `docs/results.md` (session 17) f = 0.25 slowed the cascade but did not
    /// stop it: its fines are squeezed past half their radius by their other neighbours
    /// as well.
    #[serde(default)]
    pub release_overlap: Option<f64>,
    /// Where contact forces act in each particle's average stress tensor: the
    /// undeformed surface by default ([`Lever::Surface`], also what checkpoints written
    /// before the choice existed resume with), or the paper's (PFC3D's) middle of the
    /// overlap, [`Lever::MidOverlap`].
    #[serde(default)]
    pub lever: Lever,
}

impl BreakageConfig {
    /// Simulated time from a pass to the first moment the next may run (s).
    fn first_look(&self) -> f64 {
        self.early_pass.map_or(self.interval, |e| e.min_interval)
    }
}

impl Default for BreakageConfig {
    fn default() -> Self {
        Self {
            criterion: Criterion::OctahedralShear,
            mechanism: Mechanism::Split2,
            interval: 0.003,
            early_pass: None,
            release_overlap: None,
            lever: Lever::Surface,
        }
    }
}

/// One fragment to insert.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fragment {
    /// Centre (m).
    pub position: Vector,
    /// The parent's rigid-body velocity at this centre, v + ω × (x_f − x_p) (m/s).
    pub velocity: Vector,
    /// The parent's angular velocity (rad/s).
    pub angular_velocity: Vector,
    /// Radius (m).
    pub radius: f64,
    /// Exactly the parent's mass divided by the fragment count (kg).
    pub mass: f64,
    /// Material, the parent's.
    pub material: MaterialId,
}

/// A particle that fails, and what replaces it.
#[derive(Clone, Debug, PartialEq)]
pub struct Breakage {
    /// Index of the parent in the store at the time of the pass.
    pub index: usize,
    /// Stable id of the parent.
    pub id: u64,
    /// The parent's radius (m).
    pub radius: f64,
    /// The criterion value that reached the strength (Pa).
    pub criterion_value: f64,
    /// The parent's strength (Pa).
    pub strength: f64,
    /// The parent's principal stresses and directions.
    pub principal: PrincipalStress,
    /// Elastic energy stored in the parent's contacts when it failed (J): 2/5 F_n δ per
    /// contact (exact for Hertz), half of it for a contact with another particle.
    pub stored_energy: f64,
    /// The fragments.
    pub fragments: Vec<Fragment>,
}

/// One entry of the breakage log.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BreakageEvent {
    /// Simulated time of the pass (s).
    pub time: f64,
    /// Id of the particle that broke.
    pub particle: u64,
    /// Id of its parent (`None` for an original particle).
    pub parent: Option<u64>,
    /// Its generation (0 for original particles).
    pub generation: u32,
    /// Its diameter (m).
    pub diameter: f64,
    /// The criterion value at failure (Pa): q for the paper's criterion.
    pub q: f64,
    /// Its strength (Pa).
    pub strength: f64,
    /// Principal stresses σ₁ ≥ σ₂ ≥ σ₃ (Pa, compression positive).
    pub principal_stresses: [f64; 3],
    /// Ids of the fragments.
    pub fragments: Vec<u64>,
}

#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
struct Grain {
    strength: f64,
    generation: u32,
    parent: Option<u64>,
}

/// Strengths, breakage passes and the log for one scene.
///
/// ```
/// use rapier_crush::breakage::{BreakageConfig, CrushingLayer};
/// use rapier_crush::strength::StrengthModel;
/// let layer = CrushingLayer::new(StrengthModel::weibull(3.3, 37.5e6, 2e-3), BreakageConfig::default(), 7);
/// assert!(layer.events().is_empty());
/// ```
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CrushingLayer {
    strength: StrengthModel,
    config: BreakageConfig,
    rng: ChaCha8Rng,
    /// Indexed by particle id; `None` until registered.
    grains: Vec<Option<Grain>>,
    events: Vec<BreakageEvent>,
    /// The next time a pass may run, or [`EarlyPass`] probes the packing (s).
    next_pass: f64,
    /// When the last pass ran or the clock was restarted (s); 0 in checkpoints written
    /// before early passes existed, which never have one.
    #[serde(default)]
    last_pass: f64,
    stress: Vec<Matrix>,
    /// Fragments the last pass did not test because they were not yet released.
    #[serde(skip)]
    held: usize,
}

impl CrushingLayer {
    /// A layer drawing strengths from `strength` with a ChaCha8 stream seeded by `seed`.
    pub fn new(strength: StrengthModel, config: BreakageConfig, seed: u64) -> Self {
        Self {
            strength,
            config,
            rng: ChaCha8Rng::seed_from_u64(seed),
            grains: Vec::new(),
            events: Vec::new(),
            next_pass: config.first_look(),
            last_pass: 0.0,
            stress: Vec::new(),
            held: 0,
        }
    }

    /// The strength model.
    pub fn strength_model(&self) -> &StrengthModel {
        &self.strength
    }

    /// The settings.
    pub fn config(&self) -> &BreakageConfig {
        &self.config
    }

    /// Draws a strength for every particle not yet known, in index order (so the same
    /// particles and seed give the same strengths). Original particles are generation 0.
    pub fn register(&mut self, particles: &ParticleStore) {
        for i in 0..particles.len() {
            let id = particles.id[i];
            if self.grain(id).is_none() {
                let s = self
                    .strength
                    .sample(2.0 * particles.radius[i], &mut self.rng);
                self.set_grain(
                    id,
                    Grain {
                        strength: s,
                        generation: 0,
                        parent: None,
                    },
                );
            }
        }
    }

    fn grain(&self, id: u64) -> Option<Grain> {
        self.grains.get(id as usize).copied().flatten()
    }

    fn set_grain(&mut self, id: u64, g: Grain) {
        let k = id as usize;
        if self.grains.len() <= k {
            self.grains.resize(k + 1, None);
        }
        self.grains[k] = Some(g);
    }

    /// The strength of particle `id` (Pa); infinite if unbreakable, `None` if unknown.
    pub fn strength_of(&self, id: u64) -> Option<f64> {
        self.grain(id).map(|g| g.strength)
    }

    /// The generation of particle `id` (0 for original particles).
    pub fn generation_of(&self, id: u64) -> Option<u32> {
        self.grain(id).map(|g| g.generation)
    }

    /// The breakage log.
    pub fn events(&self) -> &[BreakageEvent] {
        &self.events
    }

    /// How many fragments the last pass left untested because they still overlapped a
    /// sibling by more than [`BreakageConfig::release_overlap`] of their radius.
    pub fn held_in_last_pass(&self) -> usize {
        self.held
    }

    /// Whether a pass, or with [`EarlyPass`] a probe of the packing, is due at
    /// `time` (s).
    pub fn is_due(&self, time: f64) -> bool {
        time >= self.next_pass
    }

    /// Postpones the next pass to `interval` after `time` (to `min_interval` with
    /// [`EarlyPass`]): used to wait for the artificial energy of new fragments to
    /// dissipate.
    pub fn restart_clock(&mut self, time: f64) {
        self.last_pass = time;
        self.next_pass = time + self.config.first_look();
    }

    /// With [`EarlyPass`], whether the pass due at `time` waits because the packing is
    /// not yet static and `interval` has not run out; a waiting pass is probed again
    /// `min_interval / 10` later.
    fn waits<S: Crushable>(&mut self, solver: &S, time: f64) -> bool {
        let Some(early) = self.config.early_pass else {
            return false;
        };
        let deadline = self.last_pass + self.config.interval;
        if time >= deadline {
            return false;
        }
        let ratio = unbalanced_force_ratio(solver.particle_store(), solver, solver.gravity());
        if ratio <= early.unbalanced_force_ratio {
            return false;
        }
        self.next_pass = (time + early.probe_interval()).min(deadline);
        true
    }

    /// Tests every breakable particle against the current contacts and returns all that
    /// fail, with their fragments. The stress tensors are computed only here.
    pub fn find_breakages(
        &mut self,
        particles: &ParticleStore,
        contacts: &dyn ContactSource,
    ) -> Vec<Breakage> {
        self.evaluate(
            particles,
            contacts,
            |value, strength| value >= strength,
            None,
        )
    }

    /// Breaks the particles at `indices` now, whatever their strength, with fragments
    /// aligned with their current principal stresses: for controlled experiments (the
    /// pressure-spike measurement) and for applications that decide failure themselves.
    pub fn force_breakages(
        &mut self,
        particles: &ParticleStore,
        contacts: &dyn ContactSource,
        indices: &[usize],
    ) -> Vec<Breakage> {
        self.evaluate(particles, contacts, |_, _| true, Some(indices))
    }

    /// The criterion value of every particle (Pa), for diagnostics and outputs. It
    /// allocates its own stress tensors, so that a reader holding the layer shared (a
    /// frame writer, say) can call it.
    pub fn criterion_values(
        &self,
        particles: &ParticleStore,
        contacts: &dyn ContactSource,
    ) -> Vec<f64> {
        let mut stress = Vec::new();
        particle_stresses(particles, contacts, self.config.lever, &mut stress);
        let max_force = self.max_forces(particles, contacts);
        (0..particles.len())
            .map(|i| {
                let principal = PrincipalStress::of(&stress[i]);
                let f = max_force.get(i).copied().unwrap_or(0.0);
                self.config
                    .criterion
                    .value(&principal, f, 2.0 * particles.radius[i])
            })
            .collect()
    }

    fn max_forces(&self, particles: &ParticleStore, contacts: &dyn ContactSource) -> Vec<f64> {
        if self.config.criterion.needs_contact_forces() {
            largest_normal_force(particles.len(), contacts)
        } else {
            Vec::new()
        }
    }

    fn evaluate(
        &mut self,
        particles: &ParticleStore,
        contacts: &dyn ContactSource,
        fails: impl Fn(f64, f64) -> bool,
        only: Option<&[usize]>,
    ) -> Vec<Breakage> {
        self.register(particles);
        particle_stresses(particles, contacts, self.config.lever, &mut self.stress);
        let max_force = self.max_forces(particles, contacts);
        let energy = stored_energy(particles.len(), contacts);
        let forced = only.is_some();
        let unreleased = match self.config.release_overlap {
            Some(f) if !forced => unreleased_fragments(particles, contacts, f),
            _ => Vec::new(),
        };
        self.held = 0;
        let candidates: Vec<usize> =
            only.map_or_else(|| (0..particles.len()).collect(), <[usize]>::to_vec);
        let mut out = Vec::new();
        for i in candidates {
            let Some(g) = self.grain(particles.id[i]) else {
                continue;
            };
            let d = 2.0 * particles.radius[i];
            if (!forced && !g.strength.is_finite()) || self.stress[i] == Matrix::zeros() {
                continue;
            }
            if unreleased.get(i).copied().unwrap_or(false) {
                self.held += 1;
                continue;
            }
            let principal = PrincipalStress::of(&self.stress[i]);
            let value = self.config.criterion.value(
                &principal,
                max_force.get(i).copied().unwrap_or(0.0),
                d,
            );
            if fails(value, g.strength) {
                out.push(Breakage {
                    index: i,
                    id: particles.id[i],
                    radius: particles.radius[i],
                    criterion_value: value,
                    strength: g.strength,
                    fragments: self.fragments_of(particles, i, &principal),
                    principal,
                    stored_energy: energy[i],
                });
            }
        }
        out
    }

    fn fragments_of(
        &self,
        p: &ParticleStore,
        i: usize,
        principal: &PrincipalStress,
    ) -> Vec<Fragment> {
        let m = self.config.mechanism;
        let (x, v, w) = (p.position[i], p.velocity[i], p.angular_velocity[i]);
        let radius = m.fragment_radius(p.radius[i]);
        let mass = p.mass[i] / m.count() as f64;
        m.offsets(p.radius[i], principal)
            .into_iter()
            .map(|o| Fragment {
                position: x + o,
                velocity: v + w.cross(&o),
                angular_velocity: w,
                radius,
                mass,
                material: p.material[i],
            })
            .collect()
    }

    /// Records applied breakages: draws each fragment's strength from the size law,
    /// sets its generation to its parent's plus one, and logs the events.
    pub fn record(&mut self, time: f64, breakages: &[Breakage], fragment_ids: &[Vec<u64>]) {
        for (b, ids) in breakages.iter().zip(fragment_ids) {
            let parent = self.grain(b.id);
            let generation = parent.map_or(0, |g| g.generation);
            for (f, &id) in b.fragments.iter().zip(ids) {
                let s = self.strength.sample(2.0 * f.radius, &mut self.rng);
                self.set_grain(
                    id,
                    Grain {
                        strength: s,
                        generation: generation + 1,
                        parent: Some(b.id),
                    },
                );
            }
            self.events.push(BreakageEvent {
                time,
                particle: b.id,
                parent: parent.and_then(|g| g.parent),
                generation,
                diameter: 2.0 * b.radius,
                q: b.criterion_value,
                strength: b.strength,
                principal_stresses: b.principal.values,
                fragments: ids.clone(),
            });
        }
    }

    /// Runs a breakage pass on `solver` if one is due (and, with [`EarlyPass`], the
    /// packing is static or the interval is over): finds all failures, replaces them at
    /// once, records them, and schedules the next pass. Returns the number broken if a
    /// pass ran, `None` if none did.
    pub fn step<S: Crushable>(&mut self, solver: &mut S) -> Option<usize> {
        let time = solver.sim_time();
        if !self.is_due(time) || self.waits(solver, time) {
            return None;
        }
        self.restart_clock(time);
        let found = self.find_breakages(solver.particle_store(), &*solver);
        if found.is_empty() {
            return Some(0);
        }
        let ids = solver.apply_breakages(&found);
        self.record(time, &found, &ids);
        Some(found.len())
    }
}

/// The elastic energy stored in each particle's contacts (J): ∫F dδ = 2/5 F_n δ for a
/// Hertz contact, shared equally between two particles, wholly the particle's at a wall.
fn stored_energy(n: usize, contacts: &dyn ContactSource) -> Vec<f64> {
    let mut out = vec![0.0_f64; n];
    contacts.for_each_contact(&mut |c| {
        let w = 0.4 * (-c.force.dot(&c.normal)).max(0.0) * c.overlap;
        match c.partner {
            crate::contacts::Partner::Particle(j) => {
                out[c.particle] += 0.5 * w;
                out[j] += 0.5 * w;
            }
            crate::contacts::Partner::Wall(_) => out[c.particle] += w,
        }
    });
    out
}

/// Whether each particle is a fragment that overlaps a sibling (a fragment of the same
/// parent) by more than `fraction` of its own radius.
fn unreleased_fragments(
    particles: &ParticleStore,
    contacts: &dyn ContactSource,
    fraction: f64,
) -> Vec<bool> {
    let mut out = vec![false; particles.len()];
    contacts.for_each_contact(&mut |c| {
        let crate::contacts::Partner::Particle(j) = c.partner else {
            return;
        };
        let i = c.particle;
        if particles.are_siblings(i, j) {
            out[i] |= c.overlap > fraction * particles.radius[i];
            out[j] |= c.overlap > fraction * particles.radius[j];
        }
    });
    out
}

/// The largest normal contact force on each particle (N).
fn largest_normal_force(n: usize, contacts: &dyn ContactSource) -> Vec<f64> {
    let mut out = vec![0.0_f64; n];
    contacts.for_each_contact(&mut |c| {
        let f = -c.force.dot(&c.normal);
        out[c.particle] = out[c.particle].max(f);
        if let crate::contacts::Partner::Particle(j) = c.partner {
            out[j] = out[j].max(f);
        }
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_stored_before_the_lever_existed_keep_the_surface_lever() {
        let mut stored = serde_json::to_value(BreakageConfig::default()).unwrap();
        stored.as_object_mut().unwrap().remove("lever");
        let old: BreakageConfig = serde_json::from_value(stored).unwrap();
        assert_eq!(old.lever, Lever::Surface);
        assert_eq!(BreakageConfig::default().lever, Lever::Surface);
    }

    /// One sphere pushed by a wall with `push` (N) along z and held by another with
    /// `hold` (N): static when they are equal. Its grain is unbreakable.
    struct Pushed {
        store: ParticleStore,
        contacts: Vec<crate::contacts::ContactRecord>,
        time: f64,
    }

    impl Pushed {
        fn new(push: f64, hold: f64) -> Self {
            let mut store = ParticleStore::new();
            store.push_with_mass(
                crate::particles::Sphere::at_rest(Vector::zeros(), 1e-3, 0),
                1e-5,
            );
            let wall = |k, f: f64| crate::contacts::ContactRecord {
                particle: 0,
                partner: crate::contacts::Partner::Wall(k),
                point: Vector::zeros(),
                normal: Vector::z(),
                overlap: 1e-7,
                force: Vector::new(0.0, 0.0, f),
            };
            let contacts = vec![wall(0, push), wall(1, -hold)];
            Self {
                store,
                contacts,
                time: 0.0,
            }
        }
    }

    impl ContactSource for Pushed {
        fn for_each_contact(&self, f: &mut dyn FnMut(&crate::contacts::ContactRecord)) {
            self.contacts.for_each_contact(f);
        }
    }

    impl Crushable for Pushed {
        fn particle_store(&self) -> &ParticleStore {
            &self.store
        }
        fn sim_time(&self) -> f64 {
            self.time
        }
        fn gravity(&self) -> Vector {
            Vector::zeros()
        }
        fn apply_breakages(&mut self, _: &[Breakage]) -> Vec<Vec<u64>> {
            unreachable!("an unbreakable grain never breaks")
        }
    }

    /// Step (s), interval (s) and min_interval (s) of the pass tests: powers of two, so
    /// that every time they add up to is exact.
    const H: f64 = 1.0 / 131_072.0;
    const INTERVAL: f64 = 128.0 * H;
    const MIN_INTERVAL: f64 = 32.0 * H;

    /// The steps (in units of [`H`]) at which a layer with `early` runs passes over
    /// `steps` steps on a sphere held at step k by `hold(k)` (N) against 1 N.
    fn pass_steps(hold: impl Fn(u32) -> f64, early: Option<EarlyPass>, steps: u32) -> Vec<u32> {
        let config = BreakageConfig {
            interval: INTERVAL,
            early_pass: early,
            ..BreakageConfig::default()
        };
        let strength = StrengthModel::weibull(3.3, 1e30, 2e-3);
        let mut layer = CrushingLayer::new(strength, config, 1);
        let mut at = Vec::new();
        for k in 1..=steps {
            let mut solver = Pushed::new(1.0, hold(k));
            solver.time = f64::from(k) * H;
            if layer.step(&mut solver).is_some() {
                at.push(k);
            }
        }
        at
    }

    #[test]
    fn early_passes_run_once_the_packing_is_static_and_never_later_than_the_interval() {
        let early = EarlyPass {
            unbalanced_force_ratio: 1e-3,
            min_interval: MIN_INTERVAL,
        };
        let fixed = pass_steps(|_| 1.0, None, 384);
        assert_eq!(fixed, [128, 256, 384]);
        // Static: a pass every min_interval.
        let statics = pass_steps(|_| 1.0, Some(early), 128);
        assert_eq!(statics, [32, 64, 96, 128]);
        // Unbalanced-force ratio 0.5 / 0.75, far above 1e-3: probed, never passed early,
        // so the passes keep the interval.
        let moving = pass_steps(|_| 0.5, Some(early), 384);
        assert_eq!(moving, fixed);
        // Static from step 50: the first probe after it, probes being 3.2 steps apart
        // from step 32 (33, 36, 39, ... 49, 52), then every min_interval.
        let settling = pass_steps(|k| if k < 50 { 0.5 } else { 1.0 }, Some(early), 120);
        assert_eq!(settling, [52, 84, 116]);
    }
}
