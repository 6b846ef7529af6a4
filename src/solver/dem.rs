//! The project's own explicit DEM solver: velocity-Verlet integration of translation and
//! rotation, Verlet pair lists from a hierarchical grid, the shared Hertz–Mindlin law.
//!
//! Why velocity Verlet (kick–drift–kick): it is symplectic and second order for
//! position-dependent forces, needs one force evaluation per step, and is what LIGGGHTS
//! uses, so results compare directly. Spheres need no orientation, only angular velocity.

use super::config::DemConfig;
use super::timestep::{
    contact_omega2, density_scale_for, limit_of_omega2, rayleigh_time, TimeStep,
};
use crate::contact_law::{hertz, local_damping, ContactLaw, ContactPair};
use crate::contacts::{ContactRecord, ContactSource, Partner};
use crate::material::{effective_mass, effective_radius, EffectiveModuli, Material};
use crate::math::Vector;
use crate::neighbor::{
    PairBlocks, PairList, SearchStats, SkinCap, SkinRule, WallList, MIN_BLOCK_PARTICLES,
};
use crate::parallel::{for_each_task, max_index, threads, zip3_chunks, zip_chunks, CHEAP_CHUNK};
use crate::particles::{ParticleStore, Sphere};
use crate::walls::Wall;
use serde::{Deserialize, Serialize};
use std::ops::Range;

/// Particle–wall candidates per parallel work item.
const WALL_CHUNK: usize = 512;
/// Below this many candidate pairs a step is too short for fork–join to pay off (620
/// grains: 2 threads ran at 0.54× of one), so the pairs are taken in one loop. Both
/// paths give the same bits, so this only sets the speed: at 4,096 instead of 16,384
/// pairs (with blocks of 1,024 particles), the 17 MPa level from 2,533 grains ran 1.3
/// times faster on two threads and no slower on one (`docs/benchmarks.md`).
const BLOCKED_MIN_PAIRS: usize = 4096;
/// Blocks per thread of the blocked force loop, when the blocks are larger than
/// [`MIN_BLOCK_PARTICLES`]: enough for the threads to even out blocks of unequal work,
/// few enough that the pairs evaluated twice (those crossing into a later block) stay
/// few. At 20,000 grains on one thread, blocks of 1,024 ran at 0.88 of one loop's speed,
/// blocks of 2,500 (four per thread of two) at 0.95 (`docs/benchmarks.md`).
const BLOCKS_PER_THREAD: usize = 4;
/// Particles per parallel work item of a kick or a drift.
const PARTICLE_CHUNK: usize = 1024;
/// Below this many particles a kick or a drift runs as one work item: each particle
/// costs a few ns, and waking a second thread every step would cost more than it saves
/// (2,200 particles ran slower on two threads than on one with chunks of 1,024). Since
/// the run loop runs inside the pool and the drift also tests the skins, 5,719 particles
/// ran 12 % faster on two threads with this at 4,096 than at 8,192 (session 11).
const SERIAL_BELOW: usize = 4096;
/// The same for wall candidates, each as dear as a contact.
const WALL_SERIAL_BELOW: usize = 1024;

/// The result of the last force evaluation for one candidate pair.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
struct PairState {
    /// Force on the first particle (N).
    force: Vector,
    /// n × F_t (N): each particle's moment is its lever (r − δ/2) times this.
    moment: Vector,
    /// Overlap (m); 0 means apart.
    overlap: f64,
    /// Normal tangent stiffness 2E*√(R*δ) (N/m), for the stability limit.
    #[serde(default)]
    stiffness: f64,
}

/// The result of the last force evaluation for one particle–wall candidate.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
struct WallState {
    /// Force on the particle (N).
    force: Vector,
    /// n × F_t (N), n from the particle towards the wall.
    moment: Vector,
    /// Unit normal from the particle towards the wall.
    normal: Vector,
    /// Overlap (m); ≤ 0 means apart.
    overlap: f64,
    /// Normal tangent stiffness 2E*√(R*δ) (N/m), for the stability limit.
    #[serde(default)]
    stiffness: f64,
}

/// Force and moment on a particle (N, N m), and the summed normal stiffness of its
/// contacts (N/m), which bounds the stable step.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
struct Load {
    force: Vector,
    torque: Vector,
    #[serde(default)]
    stiffness: f64,
}

/// An explicit Hertz–Mindlin DEM solver over a [`ParticleStore`] and rigid [`Wall`]s.
///
/// ```
/// use rapier_crush::{DemConfig, DemSolver, Material, Sphere, Vector, Wall, WallShape};
/// let glass = Material::from_young(4.8e10, 0.2, 2800.0);
/// let mut dem = DemSolver::new(vec![glass], DemConfig::default());
/// dem.add_wall(Wall::new(WallShape::Plane { point: Vector::zeros(), normal: Vector::z() }));
/// let mut ball = Sphere::at_rest(Vector::new(0.0, 0.0, 0.011), 0.01, 0);
/// ball.velocity = Vector::new(0.0, 0.0, -1.0);
/// dem.add_particle(ball);
/// while dem.time() < 2e-3 {
///     dem.step();
/// }
/// assert!(dem.particles().velocity[0].z > 0.99); // elastic rebound
/// ```
#[derive(Clone, Serialize, Deserialize)]
pub struct DemSolver {
    particles: ParticleStore,
    walls: Vec<Wall>,
    materials: Vec<Material>,
    config: DemConfig,
    law: ContactLaw,
    /// E*, G* of material pairs, indexed `a * n_materials + b`.
    pair_moduli: Vec<EffectiveModuli>,
    /// E*, G* of wall–material pairs, indexed `wall * n_materials + material`.
    wall_moduli: Vec<EffectiveModuli>,
    dt: f64,
    time: f64,
    steps: u64,
    list: PairList,
    pair_state: Vec<PairState>,
    walls_near: WallList,
    wall_state: Vec<WallState>,
    load: Vec<Load>,
    dirty: bool,
    forces_valid: bool,
    /// Times the step was lowered below the rule's value by the stability limit.
    time_step_reductions: u64,
    /// The stability limit of the contacts of the last force evaluation (s).
    #[serde(default = "no_limit")]
    stability_limit: f64,
    /// Particles whose inertia was raised for their contacts' stiffness, counted each time.
    #[serde(default)]
    inertia_raises: u64,
    /// The skin rule of the last list build, for the particles relisted since; `None`
    /// before the first build (and in an older checkpoint, which then builds first).
    #[serde(default)]
    skin_rule: Option<SkinRule>,
}

/// The stability limit without contacts (s), also what an older checkpoint starts from:
/// its first force evaluation sets the real one.
fn no_limit() -> f64 {
    f64::INFINITY
}

impl DemSolver {
    /// A solver with no particles or walls.
    pub fn new(materials: Vec<Material>, config: DemConfig) -> Self {
        let n = materials.len();
        let pair_moduli = (0..n * n)
            .map(|k| EffectiveModuli::between(&materials[k / n], &materials[k % n]))
            .collect();
        Self {
            law: ContactLaw::new(&config.damping),
            particles: ParticleStore::new(),
            walls: Vec::new(),
            materials,
            config,
            pair_moduli,
            wall_moduli: Vec::new(),
            dt: 0.0,
            time: 0.0,
            steps: 0,
            list: PairList::default(),
            pair_state: Vec::new(),
            walls_near: WallList::default(),
            wall_state: Vec::new(),
            load: Vec::new(),
            dirty: true,
            forces_valid: false,
            time_step_reductions: 0,
            stability_limit: f64::INFINITY,
            inertia_raises: 0,
            skin_rule: None,
        }
    }

    /// Adds a particle and returns its index.
    pub fn add_particle(&mut self, sphere: Sphere) -> usize {
        self.dirty = true;
        self.particles.push(sphere, &self.materials)
    }

    /// Adds a wall and returns its index.
    pub fn add_wall(&mut self, wall: Wall) -> usize {
        self.dirty = true;
        self.walls.push(wall);
        self.walls.len() - 1
    }

    /// The particles.
    pub fn particles(&self) -> &ParticleStore {
        &self.particles
    }

    /// Mutable access to the particles. The solver treats the set as changed: the time
    /// step, the density scaling and the pair list are refreshed before the next step,
    /// and tangential history is carried over by particle id.
    pub fn particles_mut(&mut self) -> &mut ParticleStore {
        self.dirty = true;
        &mut self.particles
    }

    /// Multiplies every radius by `factor` (radius expansion), updating masses and the
    /// time step. The pair list is kept while the growth fits within the skins.
    pub fn scale_radii(&mut self, factor: f64) {
        let p = &mut self.particles;
        for i in 0..p.len() {
            p.radius[i] *= factor;
            p.mass[i] *= factor.powi(3);
        }
        if !self.dirty {
            self.update_mass_scale_and_dt();
        }
        self.forces_valid = false;
    }

    /// Sets particle `i`'s velocity (m/s) without invalidating anything else.
    pub fn set_velocity(&mut self, i: usize, v: Vector) {
        self.particles.velocity[i] = v;
    }

    /// The walls, with the force the particles exerted on each in the last step.
    pub fn walls(&self) -> &[Wall] {
        &self.walls
    }

    /// Mutable access to the walls (to change their velocity or position).
    pub fn walls_mut(&mut self) -> &mut [Wall] {
        &mut self.walls
    }

    /// The material table.
    pub fn materials(&self) -> &[Material] {
        &self.materials
    }

    /// The configuration.
    pub fn config(&self) -> &DemConfig {
        &self.config
    }

    /// Replaces the configuration mid-run (e.g. to change gravity after pouring). The
    /// particles, walls and contact history are kept; the time step is recomputed.
    pub fn set_config(&mut self, config: DemConfig) {
        self.law = ContactLaw::new(&config.damping);
        self.config = config;
        self.dirty = true;
    }

    /// Current time step (s); valid after the first step or [`Self::prepare`].
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Statistics of the last neighbour search, and the number of list builds so far.
    pub fn neighbor_stats(&self) -> (SearchStats, usize) {
        (self.list.search_stats(), self.list.builds())
    }

    /// How many times a few particles have been relisted instead of a list build
    /// (`DemConfig::relist_limit`).
    pub fn relists(&self) -> usize {
        self.list.relists()
    }

    /// Each particle's skin (m) as of its last listing (a list build or a relisting):
    /// the pair search lists particle i with every sphere within rᵢ + skinᵢ of it
    /// (`neighbor::verlet`). `None` while the list is out of date, after particles were
    /// added or removed; [`Self::prepare`] brings it up to date.
    pub fn skins(&self) -> Option<&[f64]> {
        (!self.dirty && self.list.tracks(self.particles.len())).then(|| self.list.skins())
    }

    /// Number of candidate pairs in the Verlet list.
    pub fn candidate_pairs(&self) -> usize {
        self.list.len()
    }

    /// Refreshes derived state (masses, time step, pair list) and evaluates the forces,
    /// if anything changed. [`Self::step`] calls it; call it directly to read `dt` first.
    pub fn prepare(&mut self) {
        let refreshed = self.dirty;
        if self.dirty {
            self.refresh();
        }
        if !self.forces_valid {
            self.compute_forces();
            self.stability_limit = self.contact_limit();
        }
        // New particles (fragments above all) can bring contacts far stiffer than the
        // Rayleigh time assumes: check them before the first step integrates them.
        if refreshed {
            self.guard_step();
        }
    }

    /// How often the step has been lowered below the rule's value by the stability limit
    /// of the contacts (checked at every step, see [`Self::step`]).
    pub fn time_step_reductions(&self) -> u64 {
        self.time_step_reductions
    }

    /// How often a particle's inertia has been raised past its density scaling because
    /// its contacts alone would have put the stability limit below the step (see
    /// [`DemConfig::density_scaling`](crate::DemConfig::density_scaling)). A count of
    /// raises, not of particles: a raise lasts until the particle set or the
    /// configuration next changes, when every inertia is recomputed from the rule, so a
    /// sphere still pressed that deep is raised again then.
    pub fn inertia_raises(&self) -> u64 {
        self.inertia_raises
    }

    /// Keeps a safety-factor step below the stability limit of the contacts just
    /// evaluated. With density scaling, each particle whose own Gershgorin row puts the
    /// limit below the step gets the inertia that puts it at twice the step (PFC's
    /// per-ball scaling from the stiffness sum); otherwise, or if that is not enough,
    /// dt is lowered to half the limit. A fixed step is never changed:
    /// [`Self::enforce_stability`] reports it.
    fn guard_step(&mut self) {
        if !matches!(self.config.time_step, TimeStep::Safety(_)) || self.dt <= self.stability_limit
        {
            return;
        }
        if self.config.density_scaling.is_some() {
            self.raise_stiff_inertia();
        }
        if self.dt > self.stability_limit {
            self.dt = 0.5 * self.stability_limit;
            self.time_step_reductions += 1;
        }
    }

    /// The stability limit of the loads just evaluated (s), as
    /// [`super::timestep::contact_stability_limit`], particles in parallel.
    fn contact_limit(&self) -> f64 {
        let (p, load) = (&self.particles, &self.load);
        limit_of_omega2(max_index(load.len(), CHEAP_CHUNK, |i| {
            contact_omega2(load[i].stiffness, p.inertial_mass(i))
        }))
    }

    /// Raises the inertial mass of every particle with 2 Σk / m > (2/dt)² so that
    /// 2 Σk / m = 1/dt², then re-measures the limit. Only inertia changes: weight, the
    /// mass balance and the stresses of a static packing are untouched.
    ///
    /// The particle keeps its linear and angular momentum, so its velocities fall by the
    /// factor its inertia rises and its kinetic energy by the same factor: a raise can
    /// only dissipate. Keeping the velocity instead would multiply the momentum, and
    /// the raise comes right after the half kick that the stiff contact gave with the
    /// old inertia. A 0.24 µm fine in the 24 MPa burst of `silica_sand_scaled.json` was
    /// kicked to 42 m/s that way, with 7e8 times its mass, and ploughed 2 mm through the
    /// packing into the base (`docs/results.md`).
    fn raise_stiff_inertia(&mut self) {
        let p = &mut self.particles;
        let dt2 = self.dt * self.dt;
        for (i, load) in self.load.iter().enumerate() {
            let omega2_dt2 = contact_omega2(load.stiffness, p.inertial_mass(i)) * dt2;
            if omega2_dt2 > 4.0 {
                p.mass_scale[i] *= omega2_dt2;
                p.velocity[i] /= omega2_dt2;
                p.angular_velocity[i] /= omega2_dt2;
                self.inertia_raises += 1;
            }
        }
        self.stability_limit = self.contact_limit();
    }

    /// Advances the system by one time step.
    ///
    /// After the new forces are evaluated, the step for the next one is checked against
    /// their stability limit and, with a safety-factor rule, lowered to half of it if it
    /// is past it. The check is at every step because a contact can stiffen past the
    /// limit within a few: a 0.15 µm fragment squeezed between the platens at 26 MPa
    /// went from stable to non-finite in 5 steps (`docs/results.md`).
    pub fn step(&mut self) {
        self.prepare();
        let dt = self.dt;
        let used_skin = self.kick_and_drift(0.5 * dt, dt);
        for wall in &mut self.walls {
            let dx = wall.velocity * dt;
            wall.shape.translate(&dx);
        }
        self.time += dt;
        if used_skin || self.walls_near.is_stale(&self.walls) {
            self.refresh_lists();
        }
        self.compute_forces();
        // The second half kick reads every load and inertia anyway, so it measures the
        // stability limit of the new forces on the way (one pass over the particles
        // fewer than `contact_limit`, with the same maximum).
        self.stability_limit = limit_of_omega2(self.kick(0.5 * dt));
        self.guard_step();
        self.steps += 1;
    }

    /// The first particle or wall whose state is not finite, as a readable message.
    pub fn check_finite(&self) -> Result<(), String> {
        self.particles.check_finite(self.time)
    }

    /// How many spheres lie wholly beyond a wall's surface
    /// ([`WallShape::is_wholly_beyond`]): *buried* in it.
    ///
    /// Every wall is solid on its far side and its contact force grows without bound with
    /// the overlap (Hertz, F ∝ δ^3/2, δ > r here), and a disk is only wholly beyond inside
    /// its rim, where its face still reaches: no wall can be passed through, so a buried
    /// sphere is a deep contact, never a lost particle. A stable step turns it: the guard
    /// keeps its wall contact inside the stability limit, so its energy stays bounded,
    /// though at the guard's edge (ω dt ≈ 1) a bounce resolved in three steps can return
    /// 15 % more energy than it brought when undamped, and 54 % of it with the scenario
    /// files' local damping (α = 0.7; `tests/solver_properties.rs`). Soft contacts bury
    /// fines in two ways. A 2 mm grain pressed on the cylinder at 30 MPa overlaps it by
    /// about 10 µm, so a sub-micron fragment caught in that contact sits inside both, held
    /// there by the grain; and a fine kicked towards a wall in a cascade can move more than
    /// its own diameter in a step (a 0.62 µm fragment at 3.7 m/s in the 19 MPa level of
    /// `fig16_surface_scaled.json`, 1.6 µm per 4.2e-7 s step) and is wholly in the wall
    /// before its contact has turned it. Either way the wall pushes it back out, so this is
    /// a count for the record (with [`Self::deepest_wall_overlap`]), not a check that stops
    /// a run; a state that the step could not hold shows up in [`Self::check_finite`].
    ///
    /// [`WallShape::is_wholly_beyond`]: crate::WallShape::is_wholly_beyond
    pub fn buried_in_walls(&self) -> usize {
        let p = &self.particles;
        self.walls
            .iter()
            .map(|wall| {
                (0..p.len())
                    .filter(|&i| wall.shape.is_wholly_beyond(&p.position[i], p.radius[i]))
                    .count()
            })
            .sum()
    }

    /// The stability limit of the contacts of the last force evaluation (s): 2/ω_max,
    /// with ω_max² bounded by max_i 2 Σ_j k_ij / m_i (Gershgorin on M⁻¹K; exact for an
    /// isolated pair of equal spheres), k the Hertz tangent stiffness 2E*√(R*δ) of each
    /// touching contact and m_i the inertial mass. Overlapping fragments are far stiffer
    /// than ordinary contacts (k ∝ √δ), which is why the limit is measured from the
    /// contacts present rather than from the Rayleigh time. Infinite without contacts.
    pub fn stability_limit(&self) -> f64 {
        self.stability_limit
    }

    /// Checks a fixed time step against the stability limit of the current contacts
    /// and returns an error that names both if it is past it. A safety-factor rule needs
    /// no call: [`Self::step`] keeps its step below the limit by itself (the reductions
    /// are counted in [`Self::time_step_reductions`]). O(1); call it after every step.
    pub fn enforce_stability(&self) -> Result<(), String> {
        let limit = self.stability_limit;
        match self.config.time_step {
            TimeStep::Fixed(dt) if dt > limit => Err(format!(
                "the fixed time step {dt:.3e} s exceeds the stability limit {limit:.3e} s of the current contacts (2/ω_max of their Hertz stiffness) at t = {:.6e} s",
                self.time
            )),
            _ => Ok(()),
        }
    }

    /// The deepest particle–wall overlap of the last force evaluation, as a fraction of
    /// the particle's radius, δ/r (0 when nothing touches a wall). A value near 1 means
    /// a centre has reached a wall's surface: the contact law is far outside its range.
    pub fn deepest_wall_overlap(&self) -> f64 {
        let r = &self.particles.radius;
        self.walls_near
            .entries
            .iter()
            .zip(&self.wall_state)
            .map(|(&[i, _], s)| s.overlap / r[i as usize])
            .fold(0.0, f64::max)
    }

    /// Elastic energy stored in all normal contacts, Σ (8/15) E* √R* δ^{5/2} (J).
    /// Tangential springs are not included (exact for frictionless systems).
    pub fn contact_energy(&self) -> f64 {
        let p = &self.particles;
        let nm = self.materials.len();
        let pairs: f64 = self
            .list
            .pairs
            .iter()
            .zip(&self.pair_state)
            .filter(|(_, s)| s.overlap > 0.0)
            .map(|(&[i, j], s)| {
                let (i, j) = (i as usize, j as usize);
                let e = self.pair_moduli[p.material[i] * nm + p.material[j]].young;
                hertz::elastic_energy(e, effective_radius(p.radius[i], p.radius[j]), s.overlap)
            })
            .sum();
        let walls: f64 = self
            .walls_near
            .entries
            .iter()
            .zip(&self.wall_state)
            .filter(|(_, s)| s.overlap > 0.0)
            .map(|(&[i, w], s)| {
                let i = i as usize;
                let e = self.wall_moduli[w as usize * nm + p.material[i]].young;
                hertz::elastic_energy(e, p.radius[i], s.overlap)
            })
            .sum();
        pairs + walls
    }

    /// The overlap allowance δ_a of a new family of fragments: sibling pairs act with
    /// min(δ₀, δ_a) of their initial overlap δ₀, where δ_a makes the Hertz energy of the
    /// family equal to `energy` (J), the energy its parent stored in its contacts.
    /// Infinite when the full overlaps store no more than that.
    fn sibling_allowance(&self, family: Range<usize>, energy: f64) -> f64 {
        let p = &self.particles;
        let nm = self.materials.len();
        let mut pairs = Vec::new();
        for i in family.clone() {
            for j in i + 1..family.end {
                let overlap = p.radius[i] + p.radius[j] - (p.position[i] - p.position[j]).norm();
                if overlap > 0.0 {
                    let e = self.pair_moduli[p.material[i] * nm + p.material[j]].young;
                    pairs.push((e, effective_radius(p.radius[i], p.radius[j]), overlap));
                }
            }
        }
        let stored = |a: f64| -> f64 {
            pairs
                .iter()
                .map(|&(e, r, d)| hertz::elastic_energy(e, r, d.min(a)))
                .sum()
        };
        let full = pairs.iter().map(|p| p.2).fold(0.0_f64, f64::max);
        if stored(full) <= energy {
            return f64::INFINITY;
        }
        // stored(a) grows monotonically from 0 at a = 0 to stored(full).
        let (mut lo, mut hi) = (0.0, full);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if stored(mid) < energy {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    }

    /// Gravitational potential energy −Σ m g·x with true masses (J).
    pub fn gravity_energy(&self) -> f64 {
        let p = &self.particles;
        -(0..p.len())
            .map(|i| p.mass[i] * self.config.gravity.dot(&p.position[i]))
            .sum::<f64>()
    }

    fn refresh(&mut self) {
        self.wall_moduli = self
            .walls
            .iter()
            .flat_map(|w| {
                self.materials
                    .iter()
                    .map(move |m| EffectiveModuli::with_wall(m, &w.material))
            })
            .collect();
        self.update_mass_scale_and_dt();
        self.rebuild_lists();
        self.dirty = false;
        self.forces_valid = false;
    }

    fn update_mass_scale_and_dt(&mut self) {
        let p = &mut self.particles;
        let (safety, fixed) = match self.config.time_step {
            TimeStep::Safety(s) => (s, None),
            TimeStep::Fixed(dt) => (0.2, Some(dt)),
        };
        for i in 0..p.len() {
            let mat = &self.materials[p.material[i]];
            p.mass_scale[i] = match self.config.density_scaling {
                Some(target) => density_scale_for(target, safety, p.radius[i], mat),
                None => 1.0,
            };
        }
        self.dt = fixed.unwrap_or_else(|| {
            (0..p.len())
                .map(|i| {
                    safety
                        * rayleigh_time(
                            p.radius[i],
                            &self.materials[p.material[i]],
                            p.mass_scale[i],
                        )
                })
                .fold(f64::INFINITY, f64::min)
        });
    }

    /// Brings the lists up to date after some particle has used its skin or a wall its
    /// own: by relisting only the particles that used their skins when they are few
    /// (`DemConfig::relist_limit`) and no wall is stale, by a build otherwise.
    fn refresh_lists(&mut self) {
        match self.few_moved() {
            Some((moved, rule)) => self.relist(&moved, &rule),
            None => self.rebuild_lists(),
        }
    }

    /// The particles that have used their skins (ascending) and the last build's skin
    /// rule, if relisting them may stand in for a build: relisting is on, no more than
    /// `relist_limit` have, the particle set is the one listed and no wall is stale.
    fn few_moved(&self) -> Option<(Vec<usize>, SkinRule)> {
        let (p, limit) = (&self.particles, self.config.relist_limit);
        let rule = self.skin_rule?;
        if limit == 0 || !self.list.tracks(p.len()) || self.walls_near.is_stale(&self.walls) {
            return None;
        }
        let moved: Vec<usize> = (0..p.len())
            .filter(|&i| self.list.has_used_skin(i, &p.position[i], p.radius[i]))
            .take(limit + 1)
            .collect();
        (moved.len() <= limit).then_some((moved, rule))
    }

    /// The skin cap of the configuration (`DemConfig::skin_cap`, `skin_cap_crowd`).
    fn skin_cap(&self) -> SkinCap {
        SkinCap {
            factor: self.config.skin_cap,
            crowd: self.config.skin_cap_crowd,
        }
    }

    /// Relists the particles in `moved` (ascending) from where they are now, with the
    /// skins `rule` gives them, keeping every other candidate ([`PairList::relist`],
    /// [`WallList::relist`]). The skin cap applies to each relisted fine, crowded or
    /// not: one particle does not show whether it is in a crowd, and a thin skin costs
    /// a relisting, not a build.
    fn relist(&mut self, moved: &[usize], rule: &SkinRule) {
        let (p, cap) = (&self.particles, self.skin_cap());
        let skin = |k: usize| cap.capped(p.radius[k], rule.skin(p.radius[k], &p.velocity[k]));
        let with_history = self.config.particle_friction > 0.0;
        self.list
            .relist(moved, &p.position, &p.radius, &p.id, skin, with_history);
        let wall_history = self.walls.iter().any(|w| w.friction > 0.0);
        self.walls_near
            .relist(moved, p, self.list.skins(), &self.walls, wall_history);
        // Each state is rewritten by the force evaluation that follows in the same step
        // (`PairContext::update` sets a listed pair's state whatever it held), so the
        // states need only the lists' lengths, without the cost of clearing them.
        self.fit_states();
    }

    /// The last force evaluations, for lists just built (and read, perhaps, before the
    /// next step): none yet.
    fn reset_states(&mut self) {
        self.pair_state.clear();
        self.wall_state.clear();
        self.fit_states();
    }

    /// One state for each listed pair and wall candidate.
    fn fit_states(&mut self) {
        self.pair_state
            .resize(self.list.len(), PairState::default());
        self.wall_state
            .resize(self.walls_near.len(), WallState::default());
    }

    fn rebuild_lists(&mut self) {
        // A list saved by an older build learns its pairs' order while the particles are
        // still numbered as it was made.
        self.list.orient_keys(&self.particles.id);
        if self.config.spatial_sort {
            let order = morton_order(&self.particles);
            self.particles.permute(&order);
        }
        let p = &self.particles;
        // The base skins' range (see `DemConfig::skin_floor`). Without a floor, large
        // particles get a skin tied to the smallest one: a wide skin round a large sphere
        // would list a crowd of small neighbours that it never touches. With one, the
        // fines no longer force a rebuild every few steps (at 30 MPa, 240 fragments of
        // 1 µm and less made one build every 4.4 steps), and the mean radius caps the
        // large. A fast particle's skin grows with its speed, so that the one fresh
        // fragment in flight does not force a rebuild of every list every few steps.
        let (lo, hi) = if self.config.skin_floor > 0.0 {
            let r_mean = p.radius.iter().sum::<f64>() / p.len().max(1) as f64;
            (self.config.skin_floor * r_mean, r_mean)
        } else {
            let r_min = p.radius.iter().copied().fold(f64::INFINITY, f64::min);
            (0.0, 2.0 * r_min)
        };
        let rule = SkinRule {
            fraction: self.config.skin_fraction,
            lo,
            hi,
            reach: self.config.skin_steps * self.dt,
        };
        let mut skin: Vec<f64> = p
            .radius
            .iter()
            .zip(&p.velocity)
            .map(|(&r, v)| rule.skin(r, v))
            .collect();
        // Any wall skin keeps the wall lists exact (a particle is listed within its own
        // skin plus the wall's); it is taken before the cap, so that capped fines do not
        // make the moving platen rebuild every list every few steps.
        let wall_skin = skin.iter().copied().fold(f64::INFINITY, f64::min);
        self.skin_cap().apply(&p.position, &p.radius, &mut skin);
        let with_history = self.config.particle_friction > 0.0;
        self.list
            .rebuild(&p.position, &p.radius, &p.id, &skin, with_history);
        let wall_history = self.walls.iter().any(|w| w.friction > 0.0);
        self.walls_near
            .rebuild(p, &skin, wall_skin, &self.walls, wall_history);
        self.skin_rule = Some(rule);
        self.reset_states();
    }

    /// Half kick: v += (h / m) F, ω += (h / I) T, with PFC local damping if enabled.
    /// Returns the largest contact frequency squared of the loads it applied (1/s²),
    /// as [`Self::contact_limit`] measures it.
    fn kick(&mut self, h: f64) -> f64 {
        let alpha = self.config.damping.local_alpha();
        let (kick, velocity, angular_velocity, _) =
            HalfKick::split(&mut self.particles, &self.load, alpha, h);
        let chunk = work_item(velocity.len(), SERIAL_BELOW, PARTICLE_CHUNK);
        let omega2 = zip_chunks(
            velocity,
            angular_velocity,
            chunk,
            chunk,
            |first, vel, ang| {
                let mut omega2_max = 0.0_f64;
                for (k, (v, w)) in vel.iter_mut().zip(ang.iter_mut()).enumerate() {
                    omega2_max = omega2_max.max(kick.apply(first + k, v, w));
                }
                omega2_max
            },
        );
        omega2.into_iter().fold(0.0, f64::max)
    }

    /// The first half kick and the drift x += v dt in one pass over the particles (each
    /// particle's arithmetic is that of the two passes, so are its bits). Returns
    /// whether some particle has now used up its skin, so that the pair list must be
    /// rebuilt (the test of [`PairList::is_stale`], made on the way instead of in a
    /// second pass over the positions).
    fn kick_and_drift(&mut self, h: f64, dt: f64) -> bool {
        let alpha = self.config.damping.local_alpha();
        let list = &self.list;
        let (kick, velocity, angular_velocity, position) =
            HalfKick::split(&mut self.particles, &self.load, alpha, h);
        let n = velocity.len();
        let tracked = list.tracks(n);
        let used_skin = zip3_chunks(
            velocity,
            angular_velocity,
            position,
            work_item(n, SERIAL_BELOW, PARTICLE_CHUNK),
            |first, vel, ang, pos| {
                let mut used = false;
                for (k, ((v, w), x)) in vel.iter_mut().zip(ang.iter_mut()).zip(pos).enumerate() {
                    let i = first + k;
                    kick.apply(i, v, w);
                    *x += *v * dt;
                    used |= tracked && list.has_used_skin(i, x, kick.radius[i]);
                }
                used
            },
        );
        !tracked || used_skin.contains(&true)
    }

    /// Evaluates every contact force, then each particle's load and each wall's force.
    fn compute_forces(&mut self) {
        let size = block_particles(self.list.len(), self.particles.len(), threads());
        if let Some(size) = size {
            self.compute_blocked(size);
        } else {
            self.compute_wall_forces();
            self.compute_and_scatter();
        }
        for wall in &mut self.walls {
            wall.force = Vector::zeros();
        }
        for (&[_, w], s) in self.walls_near.entries.iter().zip(&self.wall_state) {
            self.walls[w as usize].force -= s.force;
        }
        self.forces_valid = true;
    }

    fn pair_context(&self) -> PairContext<'_> {
        PairContext {
            p: &self.particles,
            moduli: &self.pair_moduli,
            n_materials: self.materials.len(),
            law: &self.law,
            dt: self.dt,
            friction: self.config.particle_friction,
            time: self.time,
            release: self.config.fragment_release_time,
            siblings: self.config.fragment_release_time > 0.0 || self.config.energy_capped_release,
        }
    }

    /// The pair and wall forces block by block (see [`crate::neighbor::PairBlocks`]),
    /// blocks in parallel, in one parallel section: each block first evaluates again,
    /// without keeping them, the pairs that reach into it from earlier blocks and adds
    /// their second halves to its loads; then it evaluates its own pairs, adding each to
    /// the loads it owns, and last its particles' wall contacts. Every particle's load is
    /// so summed in exactly the order of one pass over all pairs and then all walls
    /// ([`Self::compute_and_scatter`]), bit for bit, whatever the threads or the size of
    /// the blocks.
    fn compute_blocked(&mut self, block_particles: usize) {
        // The outputs are moved out for the loop so that the kernel can borrow the rest
        // of the solver (O(1), no copy).
        let mut states = std::mem::take(&mut self.pair_state);
        let mut history = std::mem::take(&mut self.list.history);
        let mut wall_states = std::mem::take(&mut self.wall_state);
        let mut wall_history = std::mem::take(&mut self.walls_near.history);
        let mut load = std::mem::take(&mut self.load);
        load.resize(self.particles.len(), Load::default());
        self.list
            .update_blocks(self.particles.len(), block_particles);
        let blocks = self.list.blocks();
        let (pairs, g) = (&self.list.pairs, self.config.gravity);
        let crossing = CrossingPairs::before_step(blocks, pairs, &history);
        let walls = WallPart {
            entries: &self.walls_near.entries,
            states: &mut wall_states,
            history: &mut wall_history,
        };
        let (ctx, wall_ctx) = (self.pair_context(), self.wall_context());
        let tasks = block_tasks(blocks, &mut load, pairs, &mut states, &mut history, walls);
        for_each_task(tasks, |task| {
            force_block(&ctx, &wall_ctx, g, &crossing, task)
        });
        self.pair_state = states;
        self.list.history = history;
        self.wall_state = wall_states;
        self.walls_near.history = wall_history;
        self.load = load;
    }

    /// The one-block path: each pair's force is added to both particles as soon as it
    /// is computed.
    fn compute_and_scatter(&mut self) {
        let mut states = std::mem::take(&mut self.pair_state);
        let mut history = std::mem::take(&mut self.list.history);
        let mut load = std::mem::take(&mut self.load);
        let ctx = self.pair_context();
        gravity_loads(&mut load, &ctx.p.mass, self.config.gravity);
        for (k, (&pair, state)) in self.list.pairs.iter().zip(&mut states).enumerate() {
            ctx.update(state, pair, history.get_mut(k));
            if state.overlap > 0.0 {
                let [i, j] = pair.map(|x| x as usize);
                load[i].add_pair(state, ctx.p.radius[i], true);
                load[j].add_pair(state, ctx.p.radius[j], false);
            }
        }
        let (entries, radius) = (&self.walls_near.entries, &ctx.p.radius);
        add_wall_loads(entries, &self.wall_state, 0, &mut load, radius);
        self.pair_state = states;
        self.list.history = history;
        self.load = load;
    }

    fn wall_context(&self) -> WallContext<'_> {
        WallContext {
            walls: &self.walls,
            moduli: &self.wall_moduli,
            n_materials: self.materials.len(),
            law: &self.law,
            dt: self.dt,
        }
    }

    /// Evaluates every wall candidate, in chunks in parallel (the one-block path; the
    /// blocked one evaluates each block's candidates in the block).
    fn compute_wall_forces(&mut self) {
        let mut states = std::mem::take(&mut self.wall_state);
        let mut history = std::mem::take(&mut self.walls_near.history);
        let (p, ctx) = (&self.particles, self.wall_context());
        let entries = &self.walls_near.entries;
        let chunk = work_item(entries.len(), WALL_SERIAL_BELOW, WALL_CHUNK);
        zip_chunks(
            &mut states,
            &mut history,
            chunk,
            chunk,
            |first, states, history| {
                let entries = &entries[first..first + states.len()];
                ctx.evaluate(p, entries, states, history);
            },
        );
        self.wall_state = states;
        self.walls_near.history = history;
    }
}

/// What a half kick reads of each particle: its true mass and density scaling, its
/// radius and its load, and the local damping coefficient.
struct HalfKick<'a> {
    mass: &'a [f64],
    scale: &'a [f64],
    radius: &'a [f64],
    load: &'a [Load],
    alpha: f64,
    h: f64,
}

impl<'a> HalfKick<'a> {
    /// The half kick of length `h` (s) by `load`, with local damping `alpha`, split off
    /// the rest of `p`: what it reads, and the velocities, angular velocities and
    /// positions.
    fn split(
        p: &'a mut ParticleStore,
        load: &'a [Load],
        alpha: f64,
        h: f64,
    ) -> (Self, &'a mut [Vector], &'a mut [Vector], &'a mut [Vector]) {
        let kick = Self {
            mass: &p.mass,
            scale: &p.mass_scale,
            radius: &p.radius,
            load,
            alpha,
            h,
        };
        (
            kick,
            &mut p.velocity,
            &mut p.angular_velocity,
            &mut p.position,
        )
    }

    /// Kicks particle i's velocity `v` and angular velocity `w`; returns its contact
    /// frequency squared (1/s²).
    #[inline(always)]
    fn apply(&self, i: usize, v: &mut Vector, w: &mut Vector) -> f64 {
        let m = self.mass[i] * self.scale[i];
        let inertia = 0.4 * m * self.radius[i] * self.radius[i];
        let Load {
            force,
            torque,
            stiffness,
        } = self.load[i];
        let (force, torque) = if self.alpha > 0.0 {
            (
                local_damping(force, v, self.alpha),
                local_damping(torque, w, self.alpha),
            )
        } else {
            (force, torque)
        };
        *v += force * (self.h / m);
        *w += torque * (self.h / inertia);
        contact_omega2(stiffness, m)
    }
}

/// The work-item size for `n` independent items: all of them at once below
/// `serial_below`, else `chunk`.
fn work_item(n: usize, serial_below: usize, chunk: usize) -> usize {
    if n < serial_below {
        n.max(1)
    } else {
        chunk
    }
}

/// The particles per block of the blocked force loop over `n_pairs` candidate pairs and
/// `n_particles` particles on `threads` threads, or `None` for the one-loop path: when
/// one thread would run every block in turn, or the pairs are too few for fork–join to
/// pay. Both paths, and every block size, give the same bits; this sets only the speed.
fn block_particles(n_pairs: usize, n_particles: usize, threads: usize) -> Option<usize> {
    let worth_splitting = threads > 1 && n_pairs >= BLOCKED_MIN_PAIRS;
    worth_splitting.then(|| {
        n_particles
            .div_ceil(BLOCKS_PER_THREAD * threads)
            .max(MIN_BLOCK_PARTICLES)
    })
}

/// Resets the loads to the weight of each particle (true mass times gravity).
fn gravity_loads(load: &mut Vec<Load>, mass: &[f64], g: Vector) {
    load.clear();
    load.extend(mass.iter().map(|&m| Load::weight(m, g)));
}

/// One block of the blocked force loop: the loads of its particles, its pairs with their
/// states and tangential histories (the histories empty without friction), and its
/// particles' wall candidates.
struct BlockTask<'a> {
    block: usize,
    particles: Range<usize>,
    load: &'a mut [Load],
    pairs: &'a [[u32; 2]],
    states: &'a mut [PairState],
    history: &'a mut [Vector],
    walls: WallPart<'a>,
}

/// Everything a particle–wall contact reads besides the particles.
struct WallContext<'a> {
    walls: &'a [Wall],
    /// E*, G* of wall–material pairs, indexed `wall * n_materials + material`.
    moduli: &'a [EffectiveModuli],
    n_materials: usize,
    law: &'a ContactLaw,
    dt: f64,
}

impl WallContext<'_> {
    /// Evaluates the wall candidates `entries` into `states`, advancing their
    /// tangential `history` (empty without wall friction).
    fn evaluate(
        &self,
        p: &ParticleStore,
        entries: &[[u32; 2]],
        states: &mut [WallState],
        history: &mut [Vector],
    ) {
        for (k, (state, &[i, w])) in states.iter_mut().zip(entries).enumerate() {
            let (i, w) = (i as usize, w as usize);
            let em = self.moduli[w * self.n_materials + p.material[i]];
            let wall = &self.walls[w];
            *state = wall_contact(p, i, wall, em, self.law, self.dt, history.get_mut(k));
        }
    }
}

/// Wall candidates (sorted by particle) with their states and histories.
struct WallPart<'a> {
    entries: &'a [[u32; 2]],
    states: &'a mut [WallState],
    history: &'a mut [Vector],
}

/// Adds the wall forces of `entries` to the loads of particles `first..`, in entry
/// order.
fn add_wall_loads(
    entries: &[[u32; 2]],
    states: &[WallState],
    first: usize,
    loads: &mut [Load],
    radius: &[f64],
) {
    for (&[i, _], s) in entries.iter().zip(states) {
        let i = i as usize;
        loads[i - first].add_wall(s, radius[i]);
    }
}

/// The pairs that reach from one block into a later one, as the later block reads them.
struct CrossingPairs<'a> {
    blocks: &'a PairBlocks,
    pairs: &'a [[u32; 2]],
    /// Their tangential histories as they were before the step, in
    /// [`PairBlocks::crossing`] order; empty without friction.
    history: Vec<Vector>,
}

impl<'a> CrossingPairs<'a> {
    /// Copies the crossing pairs' histories: the block that owns such a pair advances
    /// its history while the block it reaches into evaluates it again.
    fn before_step(blocks: &'a PairBlocks, pairs: &'a [[u32; 2]], history: &[Vector]) -> Self {
        let history = if history.is_empty() {
            Vec::new()
        } else {
            blocks.crossing().map(|k| history[k]).collect()
        };
        Self {
            blocks,
            pairs,
            history,
        }
    }

    /// Evaluates, without keeping anything, each pair that reaches into block `b`, in
    /// ascending pair order, and passes its second particle and state to `f` when the
    /// pair is in contact. Same inputs, same bits: the state is the one the owning block
    /// computes.
    fn evaluate_into(&self, b: usize, ctx: &PairContext<'_>, mut f: impl FnMut(usize, &PairState)) {
        for (c, k) in self.blocks.crossing_into(b) {
            let pair = self.pairs[k];
            let mut xi = self.history.get(c).copied();
            if let Some(state) = ctx.evaluate(pair, xi.as_mut()) {
                f(pair[1] as usize, &state);
            }
        }
    }
}

/// One block's part of the blocked force loop. Its particles' loads start from their
/// weight; then come the second halves of the pairs that reach into the block from
/// earlier ones, then the block's own pairs, each evaluated and added to the loads the
/// block owns, then its particles' wall contacts, evaluated and added. Within a
/// particle's load that is ascending pair order, then entry order: the order of one
/// pass over everything.
fn force_block(
    ctx: &PairContext<'_>,
    wall_ctx: &WallContext<'_>,
    g: Vector,
    crossing: &CrossingPairs<'_>,
    task: BlockTask<'_>,
) {
    let BlockTask {
        block,
        particles,
        load,
        pairs,
        states,
        history,
        walls,
    } = task;
    let p = ctx.p;
    for (l, &m) in load.iter_mut().zip(&p.mass[particles.clone()]) {
        *l = Load::weight(m, g);
    }
    crossing.evaluate_into(block, ctx, |j, state| {
        load[j - particles.start].add_pair(state, p.radius[j], false);
    });
    for (k, (&pair, state)) in pairs.iter().zip(states.iter_mut()).enumerate() {
        ctx.update(state, pair, history.get_mut(k));
        if state.overlap > 0.0 {
            let [i, j] = pair.map(|x| x as usize);
            load[i - particles.start].add_pair(state, p.radius[i], true);
            if j < particles.end {
                load[j - particles.start].add_pair(state, p.radius[j], false);
            }
        }
    }
    wall_ctx.evaluate(p, walls.entries, walls.states, walls.history);
    add_wall_loads(
        walls.entries,
        walls.states,
        particles.start,
        load,
        &p.radius,
    );
}

/// Splits the first `n` items off `rest` (all that is left if fewer).
fn split_front<'a, T>(rest: &mut &'a mut [T], n: usize) -> &'a mut [T] {
    let n = n.min(rest.len());
    let (front, back) = std::mem::take(rest).split_at_mut(n);
    *rest = back;
    front
}

/// Cuts the loads, pairs, pair states, wall candidates and their states, and the
/// histories (empty without friction) into the blocks' disjoint pieces.
fn block_tasks<'a>(
    blocks: &PairBlocks,
    mut load: &'a mut [Load],
    pairs: &'a [[u32; 2]],
    mut states: &'a mut [PairState],
    mut history: &'a mut [Vector],
    walls: WallPart<'a>,
) -> Vec<BlockTask<'a>> {
    let WallPart {
        entries,
        states: mut wall_states,
        history: mut wall_history,
    } = walls;
    let mut tasks = Vec::with_capacity(blocks.len());
    let mut wall_lo = 0;
    for b in 0..blocks.len() {
        let (particles, range) = blocks.block(b);
        let wall_hi = entries.partition_point(|&[i, _]| (i as usize) < particles.end);
        let n_walls = wall_hi - wall_lo;
        tasks.push(BlockTask {
            block: b,
            load: split_front(&mut load, particles.len()),
            particles,
            pairs: &pairs[range.clone()],
            states: split_front(&mut states, range.len()),
            history: split_front(&mut history, range.len()),
            walls: WallPart {
                entries: &entries[wall_lo..wall_hi],
                states: split_front(&mut wall_states, n_walls),
                history: split_front(&mut wall_history, n_walls),
            },
        });
        wall_lo = wall_hi;
    }
    tasks
}

impl Load {
    /// The load of a particle of true mass `m` (kg) under gravity `g` (m/s²) alone.
    #[inline]
    fn weight(m: f64, g: Vector) -> Self {
        Self {
            force: g * m,
            ..Self::default()
        }
    }

    /// Adds a pair's force (with the sign for the first or second particle) and moment.
    #[inline]
    fn add_pair(&mut self, s: &PairState, radius: f64, first: bool) {
        if first {
            self.force += s.force;
        } else {
            self.force -= s.force;
        }
        self.torque += s.moment * (radius - 0.5 * s.overlap);
        self.stiffness += s.stiffness;
    }

    #[inline]
    fn add_wall(&mut self, s: &WallState, radius: f64) {
        if s.overlap > 0.0 {
            self.force += s.force;
            self.torque += s.moment * (radius - 0.5 * s.overlap);
            self.stiffness += s.stiffness;
        }
    }
}

/// Everything the pair kernel reads.
struct PairContext<'a> {
    p: &'a ParticleStore,
    moduli: &'a [EffectiveModuli],
    n_materials: usize,
    law: &'a ContactLaw,
    dt: f64,
    friction: f64,
    /// Current time (s) and the fragment release time (s), see [`DemConfig`].
    time: f64,
    release: f64,
    /// Whether sibling fragments interact differently at all (a ramp or an energy cap);
    /// when not, the kernel never reads the family arrays.
    siblings: bool,
}

impl PairContext<'_> {
    /// Re-evaluates a candidate pair into `state`. Most candidates stay apart from step
    /// to step; their state is then left untouched, which halves the memory traffic.
    /// Forced inline: called from the block closure it was not, and returning the
    /// state through memory made the blocked loop 20 % slower.
    #[inline(always)]
    fn update(&self, state: &mut PairState, pair: [u32; 2], xi: Option<&mut Vector>) {
        match self.evaluate(pair, xi) {
            Some(s) => *state = s,
            None if state.overlap != 0.0 => *state = PairState::default(),
            None => {}
        }
    }

    /// The force between the two particles of a candidate pair, `None` when apart. Apart,
    /// the tangential history is cleared: it lives exactly as long as the contact.
    #[inline(always)]
    fn evaluate(&self, [i, j]: [u32; 2], xi: Option<&mut Vector>) -> Option<PairState> {
        let p = self.p;
        let (i, j) = (i as usize, j as usize);
        let (ri, rj) = (p.radius[i], p.radius[j]);
        let d = p.position[j] - p.position[i];
        let dist2 = d.norm_squared();
        let reach = ri + rj;
        if dist2 >= reach * reach {
            // Most apart pairs have no history left to clear: only test it, so that
            // their cache lines are not written back every step.
            if let Some(xi) = xi.filter(|xi| **xi != Vector::zeros()) {
                *xi = Vector::zeros();
            }
            return None;
        }
        let dist = dist2.sqrt();
        let n = d / dist;
        let overlap = reach - dist - self.sibling_reference(i, j);
        if overlap <= 0.0 {
            return None;
        }
        let (li, lj) = (ri - 0.5 * overlap, rj - 0.5 * overlap);
        let v_rel = (p.velocity[j] - p.angular_velocity[j].cross(&n) * lj)
            - (p.velocity[i] + p.angular_velocity[i].cross(&n) * li);
        let em = self.moduli[p.material[i] * self.n_materials + p.material[j]];
        let pair = ContactPair {
            e_eff: em.young,
            g_eff: em.shear,
            r_eff: effective_radius(ri, rj),
            m_eff: effective_mass(p.inertial_mass(i), p.inertial_mass(j)),
            friction: self.friction,
        };
        let f = self.law.evaluate(&pair, overlap, &n, &v_rel, xi, self.dt);
        let scale = self.sibling_scale(i, j);
        Some(PairState {
            force: f.total * scale,
            moment: n.cross(&f.tangential) * scale,
            overlap,
            stiffness: f.stiffness,
        })
    }

    /// Whether i and j are fragments of the same parent, when siblings are treated
    /// apart at all.
    #[inline]
    fn siblings(&self, i: usize, j: usize) -> bool {
        self.siblings && self.p.are_siblings(i, j)
    }

    /// The part of a sibling pair's overlap that does not act (m): their initial overlap
    /// in excess of the family's allowance (energy-capped release). 0 for other pairs.
    /// Forced inline, as [`Self::sibling_scale`]: as a call, the test of a flag that is
    /// false in most runs cost about 0.7 % of a step.
    #[inline(always)]
    fn sibling_reference(&self, i: usize, j: usize) -> f64 {
        if !self.siblings(i, j) {
            return 0.0;
        }
        let p = self.p;
        let initial = p.radius[i] + p.radius[j] - (p.birth_offset[i] - p.birth_offset[j]).norm();
        (initial - p.sibling_allowance[i]).max(0.0)
    }

    /// The factor on the force between two fragments of the same parent: a ramp from 0
    /// to 1 over the release time after their birth, so that their initial overlap is
    /// released gradually instead of as a pressure spike. 1 for any other pair.
    #[inline(always)]
    fn sibling_scale(&self, i: usize, j: usize) -> f64 {
        if self.release <= 0.0 || !self.siblings(i, j) {
            return 1.0;
        }
        ((self.time - self.p.birth[i]) / self.release).clamp(0.0, 1.0)
    }
}

/// Evaluates one particle–wall candidate.
#[inline]
fn wall_contact(
    p: &ParticleStore,
    i: usize,
    wall: &Wall,
    em: EffectiveModuli,
    law: &ContactLaw,
    dt: f64,
    history: Option<&mut Vector>,
) -> WallState {
    let touch = wall.shape.touch(&p.position[i], p.radius[i]);
    let Some(touch) = touch.filter(|t| t.overlap > 0.0) else {
        if let Some(h) = history {
            *h = Vector::zeros();
        }
        return WallState {
            overlap: touch.map_or(f64::NEG_INFINITY, |t| t.overlap),
            ..Default::default()
        };
    };
    let n = touch.normal;
    let lever = p.radius[i] - 0.5 * touch.overlap;
    let v_rel = wall.velocity - (p.velocity[i] + p.angular_velocity[i].cross(&n) * lever);
    let pair = ContactPair {
        e_eff: em.young,
        g_eff: em.shear,
        r_eff: p.radius[i],
        m_eff: p.inertial_mass(i),
        friction: wall.friction,
    };
    let f = law.evaluate(&pair, touch.overlap, &n, &v_rel, history, dt);
    WallState {
        force: f.total,
        moment: n.cross(&f.tangential),
        normal: n,
        overlap: touch.overlap,
        stiffness: f.stiffness,
    }
}

/// The permutation that sorts particles along a Morton (Z-order) curve of cells about
/// one mean diameter wide; ties keep their order, so the result is deterministic.
fn morton_order(p: &ParticleStore) -> Vec<usize> {
    let n = p.len();
    if n == 0 {
        return Vec::new();
    }
    let lo = p
        .position
        .iter()
        .fold(Vector::repeat(f64::INFINITY), |a, x| a.inf(x));
    let cell = 2.0 * p.radius.iter().sum::<f64>() / n as f64;
    let spread = |v: f64| -> u64 {
        // Interleave the low 21 bits with two zero bits between each.
        let mut x = (v / cell).clamp(0.0, 2_097_151.0) as u64;
        x = (x | (x << 32)) & 0x1f_0000_0000_ffff;
        x = (x | (x << 16)) & 0x1f_0000_ff00_00ff;
        x = (x | (x << 8)) & 0x100f_00f0_0f00_f00f;
        x = (x | (x << 4)) & 0x10c3_0c30_c30c_30c3;
        (x | (x << 2)) & 0x1249_2492_4924_9249
    };
    let key: Vec<u64> = p
        .position
        .iter()
        .map(|x| {
            let d = x - lo;
            spread(d.x) | (spread(d.y) << 1) | (spread(d.z) << 2)
        })
        .collect();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_unstable_by_key(|&i| (key[i], i));
    order
}

impl crate::breakage::Crushable for DemSolver {
    fn particle_store(&self) -> &ParticleStore {
        &self.particles
    }

    fn sim_time(&self) -> f64 {
        self.time
    }

    fn gravity(&self) -> Vector {
        self.config.gravity
    }

    fn apply_breakages(&mut self, breakages: &[crate::breakage::Breakage]) -> Vec<Vec<u64>> {
        self.dirty = true;
        let first_new = self.particles.len() - breakages.len();
        let ids = self.particles.apply_breakages(breakages, self.time);
        if self.config.energy_capped_release {
            let mut k = first_new;
            for (b, new) in breakages.iter().zip(&ids) {
                let family = k..k + new.len();
                let allowance = self.sibling_allowance(family.clone(), b.stored_energy);
                for i in family {
                    self.particles.sibling_allowance[i] = allowance;
                }
                k += new.len();
            }
        }
        ids
    }
}

impl ContactSource for DemSolver {
    fn for_each_contact(&self, f: &mut dyn FnMut(&ContactRecord)) {
        let p = &self.particles;
        for (&[i, j], s) in self.list.pairs.iter().zip(&self.pair_state) {
            if s.overlap <= 0.0 {
                continue;
            }
            let (i, j) = (i as usize, j as usize);
            let d = p.position[j] - p.position[i];
            let n = d / d.norm();
            f(&ContactRecord {
                particle: i,
                partner: Partner::Particle(j),
                point: p.position[i] + n * (p.radius[i] - 0.5 * s.overlap),
                normal: n,
                overlap: s.overlap,
                force: s.force,
            });
        }
        for (&[i, w], s) in self.walls_near.entries.iter().zip(&self.wall_state) {
            if s.overlap <= 0.0 {
                continue;
            }
            let i = i as usize;
            f(&ContactRecord {
                particle: i,
                partner: Partner::Wall(w as usize),
                point: p.position[i] + s.normal * (p.radius[i] - 0.5 * s.overlap),
                normal: s.normal,
                overlap: s.overlap,
                force: s.force,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact_law::Damping;

    /// A cubic lattice of touching, spinning, moving spheres: every face neighbour in
    /// contact, with friction, so that both force paths have work and history to do;
    /// its bottom layer is pressed 1 µm into a plane, so that they add wall loads too.
    fn lattice(side: usize) -> DemSolver {
        let quartz = Material::new(28e9, 0.25, 2650.0);
        let config = DemConfig::default()
            .with_friction(0.5)
            .with_damping(Damping::Viscous { restitution: 0.7 });
        let mut dem = DemSolver::new(vec![quartz], config);
        for k in 0..side * side * side {
            let (i, j, l) = (k % side, (k / side) % side, k / (side * side));
            let x = Vector::new(i as f64, j as f64, l as f64) * 1.99e-3;
            let wobble = ((k * 7919) % 101) as f64 / 101.0 - 0.5;
            dem.add_particle(Sphere {
                velocity: Vector::new(wobble, -wobble, 0.5 * wobble),
                angular_velocity: Vector::new(30.0 * wobble, 10.0, -20.0 * wobble),
                ..Sphere::at_rest(x, 1e-3, 0)
            });
        }
        dem.add_wall(Wall::new(crate::WallShape::Plane {
            point: Vector::new(0.0, 0.0, -0.999e-3),
            normal: Vector::z(),
        }));
        dem.prepare();
        dem
    }

    #[test]
    fn blocked_and_one_block_forces_agree_bit_for_bit() {
        let dem = lattice(20);
        assert!(dem.list.len() >= BLOCKED_MIN_PAIRS, "{}", dem.list.len());
        let mut single = dem.clone();
        single.compute_wall_forces();
        single.compute_and_scatter();
        assert!(single.load.iter().any(|l| l.torque != Vector::zeros()));
        // The smallest blocks, and blocks of a size that is no power of two.
        for size in [MIN_BLOCK_PARTICLES, 2500] {
            let mut blocked = dem.clone();
            blocked.compute_blocked(size);
            let blocks = blocked.list.blocks();
            assert!(blocks.len() >= 4, "{} blocks of {size}", blocks.len());
            let crossing_contacts = blocks
                .crossing()
                .filter(|&k| blocked.pair_state[k].overlap > 0.0)
                .count();
            assert!(
                crossing_contacts > 100,
                "{crossing_contacts} contacts cross blocks of {size}"
            );
            let wall_contacts = blocked.wall_state.iter().filter(|s| s.overlap > 0.0);
            assert!(
                wall_contacts.count() >= 400,
                "the whole bottom layer on the plane"
            );
            for (a, b) in blocked.load.iter().zip(&single.load) {
                assert_eq!(a.force, b.force);
                assert_eq!(a.torque, b.torque);
                assert_eq!(a.stiffness.to_bits(), b.stiffness.to_bits());
            }
            assert_eq!(blocked.list.history, single.list.history);
            for (a, b) in blocked.wall_state.iter().zip(&single.wall_state) {
                assert_eq!(
                    (a.force, a.overlap.to_bits()),
                    (b.force, b.overlap.to_bits())
                );
            }
        }
    }

    #[test]
    fn one_thread_or_few_pairs_take_the_one_loop_path() {
        assert_eq!(block_particles(1_000_000, 20_000, 1), None);
        assert_eq!(block_particles(BLOCKED_MIN_PAIRS - 1, 20_000, 2), None);
        let at = |n_particles| block_particles(BLOCKED_MIN_PAIRS, n_particles, 2);
        assert_eq!(at(2_533), Some(MIN_BLOCK_PARTICLES));
        assert_eq!(at(20_000), Some(2_500));
    }

    #[test]
    fn skins_are_those_the_list_was_built_with_and_none_while_it_is_out_of_date() {
        let mut dem = lattice(3);
        let skins = dem.skins().expect("prepared").to_vec();
        assert_eq!(skins.len(), 27);
        assert!(skins.iter().all(|&s| s > 0.0 && s <= 1e-3), "{skins:?}");
        assert_eq!(skins, dem.list.skins());
        dem.add_particle(Sphere::at_rest(Vector::new(0.0, 0.0, 8e-3), 1e-3, 0));
        assert!(dem.skins().is_none());
        dem.prepare();
        assert_eq!(dem.skins().map(<[f64]>::len), Some(28));
    }
}
