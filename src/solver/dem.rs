//! The project's own explicit DEM solver: velocity-Verlet integration of translation and
//! rotation, Verlet pair lists from a hierarchical grid, the shared Hertz–Mindlin law.
//!
//! Why velocity Verlet (kick–drift–kick): it is symplectic and second order for
//! position-dependent forces, needs one force evaluation per step, and is what LIGGGHTS
//! uses, so results compare directly. Spheres need no orientation, only angular velocity.

use super::config::DemConfig;
use super::parallel::zip_chunks;
use super::timestep::{density_scale_for, rayleigh_time, TimeStep};
use crate::contact_law::{hertz, ContactLaw, ContactPair};
use crate::contacts::{ContactRecord, ContactSource, Partner};
use crate::material::{effective_mass, effective_radius, EffectiveModuli, Material};
use crate::math::Vector;
use crate::neighbor::{PairList, SearchStats};
use crate::particles::{ParticleStore, Sphere};
use crate::walls::Wall;
use std::collections::HashMap;

/// Pairs per parallel work item.
const PAIR_CHUNK: usize = 512;
/// Particles per parallel work item.
const PARTICLE_CHUNK: usize = 256;

/// The result of the last force evaluation for one candidate pair.
#[derive(Clone, Copy, Debug, Default)]
struct PairState {
    /// Force on the first particle (N).
    force: Vector,
    /// n × F_t (N): each particle's moment is its lever (r − δ/2) times this.
    moment: Vector,
    /// Overlap (m); ≤ 0 means apart (then it is minus the gap).
    overlap: f64,
}

/// The state of one particle–wall contact.
#[derive(Clone, Copy, Debug, Default)]
struct WallState {
    force: Vector,
    normal: Vector,
    overlap: f64,
    /// Tangential displacement (m), used only when the wall has friction.
    history: Vector,
}

/// Force and moment on a particle (N, N m).
#[derive(Clone, Copy, Debug, Default)]
struct Load {
    force: Vector,
    torque: Vector,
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
    /// Indexed `particle * n_walls + wall`.
    wall_state: Vec<WallState>,
    /// Particle ids in the order `wall_state` was laid out.
    wall_state_ids: Vec<u64>,
    load: Vec<Load>,
    dirty: bool,
    forces_valid: bool,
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
            wall_state: Vec::new(),
            wall_state_ids: Vec::new(),
            load: Vec::new(),
            dirty: true,
            forces_valid: false,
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

    /// Number of candidate pairs in the Verlet list.
    pub fn candidate_pairs(&self) -> usize {
        self.list.len()
    }

    /// Refreshes derived state (masses, time step, pair list) and evaluates the forces,
    /// if anything changed. [`Self::step`] calls it; call it directly to read `dt` first.
    pub fn prepare(&mut self) {
        if self.dirty {
            self.refresh();
        }
        if !self.forces_valid {
            self.compute_forces();
        }
    }

    /// Advances the system by one time step.
    pub fn step(&mut self) {
        self.prepare();
        let dt = self.dt;
        self.kick(0.5 * dt);
        self.drift(dt);
        for wall in &mut self.walls {
            let dx = wall.velocity * dt;
            wall.shape.translate(&dx);
        }
        self.time += dt;
        if self.list.is_stale(&self.particles.position) {
            self.rebuild_list();
        }
        self.compute_forces();
        self.kick(0.5 * dt);
        self.steps += 1;
    }

    /// The first particle or wall whose state is not finite, as a readable message.
    pub fn check_finite(&self) -> Result<(), String> {
        let p = &self.particles;
        for i in 0..p.len() {
            let ok = p.position[i].iter().all(|v| v.is_finite())
                && p.velocity[i].iter().all(|v| v.is_finite())
                && p.angular_velocity[i].iter().all(|v| v.is_finite());
            if !ok {
                return Err(format!(
                    "particle {} (id {}) has a non-finite state at t = {:.6e} s",
                    i, p.id[i], self.time
                ));
            }
        }
        Ok(())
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
        let nw = self.walls.len();
        let walls: f64 = self
            .wall_state
            .iter()
            .enumerate()
            .filter(|(_, s)| s.overlap > 0.0)
            .map(|(k, s)| {
                let (i, w) = (k / nw, k % nw);
                let e = self.wall_moduli[w * nm + p.material[i]].young;
                hertz::elastic_energy(e, p.radius[i], s.overlap)
            })
            .sum();
        pairs + walls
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
        self.remap_wall_state();
        self.rebuild_list();
        self.dirty = false;
        self.forces_valid = false;
    }

    /// Carries wall-contact history over a change of the particle set, by particle id.
    fn remap_wall_state(&mut self) {
        let nw = self.walls.len();
        let ids = &self.particles.id;
        if self.wall_state_ids == *ids && self.wall_state.len() == ids.len() * nw {
            return;
        }
        let old: HashMap<(u64, usize), Vector> = if nw == 0 {
            HashMap::new()
        } else {
            self.wall_state
                .chunks(nw)
                .zip(&self.wall_state_ids)
                .flat_map(|(states, &id)| {
                    states
                        .iter()
                        .enumerate()
                        .map(move |(w, s)| ((id, w), s.history))
                })
                .filter(|(_, h)| h.norm_squared() > 0.0)
                .collect()
        };
        self.wall_state = ids
            .iter()
            .flat_map(|&id| {
                let old = &old;
                (0..nw).map(move |w| WallState {
                    history: old.get(&(id, w)).copied().unwrap_or_else(Vector::zeros),
                    ..Default::default()
                })
            })
            .collect();
        self.wall_state_ids = ids.clone();
    }

    fn rebuild_list(&mut self) {
        let p = &self.particles;
        let r_min = p.radius.iter().copied().fold(f64::INFINITY, f64::min);
        // Large particles get a skin tied to the smallest one: small particles trigger
        // rebuilds anyway, and a wide skin round a large sphere would list a crowd of
        // small neighbours that it never touches.
        let skin: Vec<f64> = p
            .radius
            .iter()
            .map(|&r| self.config.skin_fraction * r.min(2.0 * r_min))
            .collect();
        let with_history = self.config.particle_friction > 0.0;
        self.list
            .rebuild(&p.position, &p.radius, &p.id, &skin, with_history);
        self.pair_state.clear();
        self.pair_state
            .resize(self.list.len(), PairState::default());
    }

    /// Half kick: v += (h / m) F, ω += (h / I) T, with PFC local damping if enabled.
    fn kick(&mut self, h: f64) {
        let alpha = self.config.damping.local_alpha();
        let p = &mut self.particles;
        for i in 0..p.len() {
            let m = p.mass[i] * p.mass_scale[i];
            let inertia = 0.4 * m * p.radius[i] * p.radius[i];
            let Load { force, torque } = self.load[i];
            let (force, torque) = if alpha > 0.0 {
                (
                    local_damping(force, &p.velocity[i], alpha),
                    local_damping(torque, &p.angular_velocity[i], alpha),
                )
            } else {
                (force, torque)
            };
            p.velocity[i] += force * (h / m);
            p.angular_velocity[i] += torque * (h / inertia);
        }
    }

    fn drift(&mut self, dt: f64) {
        let p = &mut self.particles;
        for (x, v) in p.position.iter_mut().zip(&p.velocity) {
            *x += v * dt;
        }
    }

    /// Evaluates every contact force, then each particle's load and each wall's force.
    fn compute_forces(&mut self) {
        self.compute_pair_forces();
        self.gather_loads();
        let nw = self.walls.len();
        for wall in &mut self.walls {
            wall.force = Vector::zeros();
        }
        if nw > 0 {
            for states in self.wall_state.chunks(nw) {
                for (wall, s) in self.walls.iter_mut().zip(states) {
                    wall.force -= s.force;
                }
            }
        }
        self.forces_valid = true;
    }

    fn compute_pair_forces(&mut self) {
        let p = &self.particles;
        let nm = self.materials.len();
        let (law, dt, mu) = (&self.law, self.dt, self.config.particle_friction);
        let pairs = &self.list.pairs;
        let moduli = &self.pair_moduli;
        zip_chunks(
            &mut self.pair_state,
            &mut self.list.history,
            PAIR_CHUNK,
            PAIR_CHUNK,
            |first, states, history| {
                for (k, state) in states.iter_mut().enumerate() {
                    let [i, j] = pairs[first + k];
                    let (i, j) = (i as usize, j as usize);
                    let xi = history.get_mut(k);
                    let (ri, rj) = (p.radius[i], p.radius[j]);
                    let d = p.position[j] - p.position[i];
                    let dist2 = d.norm_squared();
                    let reach = ri + rj;
                    if dist2 >= reach * reach {
                        *state = PairState {
                            overlap: reach - dist2.sqrt(),
                            ..Default::default()
                        };
                        if let Some(xi) = xi {
                            *xi = Vector::zeros();
                        }
                        continue;
                    }
                    let dist = dist2.sqrt();
                    let n = d / dist;
                    let overlap = reach - dist;
                    let (li, lj) = (ri - 0.5 * overlap, rj - 0.5 * overlap);
                    let v_rel = (p.velocity[j] - p.angular_velocity[j].cross(&n) * lj)
                        - (p.velocity[i] + p.angular_velocity[i].cross(&n) * li);
                    let em = moduli[p.material[i] * nm + p.material[j]];
                    let pair = ContactPair {
                        e_eff: em.young,
                        g_eff: em.shear,
                        r_eff: effective_radius(ri, rj),
                        m_eff: effective_mass(p.inertial_mass(i), p.inertial_mass(j)),
                        friction: mu,
                    };
                    let f = law.evaluate(&pair, overlap, &n, &v_rel, xi, dt);
                    *state = PairState {
                        force: f.total,
                        moment: n.cross(&f.tangential),
                        overlap,
                    };
                }
            },
        );
    }

    /// Sums each particle's pair forces (in pair order: thread-count independent), adds
    /// gravity and the wall contacts.
    fn gather_loads(&mut self) {
        let n = self.particles.len();
        self.load.resize(n, Load::default());
        let nw = self.walls.len();
        let nm = self.materials.len();
        let p = &self.particles;
        let (list, states) = (&self.list, &self.pair_state);
        let (walls, wall_moduli) = (&self.walls, &self.wall_moduli);
        let (law, dt, g) = (&self.law, self.dt, self.config.gravity);
        zip_chunks(
            &mut self.load,
            &mut self.wall_state,
            PARTICLE_CHUNK,
            PARTICLE_CHUNK * nw,
            |first, loads, wall_states| {
                for (k, load) in loads.iter_mut().enumerate() {
                    let i = first + k;
                    let mut force = g * p.mass[i];
                    let mut torque = Vector::zeros();
                    for &pk in list.pairs_of(i) {
                        let s = &states[pk as usize];
                        if s.overlap <= 0.0 {
                            continue;
                        }
                        if list.pairs[pk as usize][0] as usize == i {
                            force += s.force;
                        } else {
                            force -= s.force;
                        }
                        torque += s.moment * (p.radius[i] - 0.5 * s.overlap);
                    }
                    if nw > 0 {
                        let ws = &mut wall_states[k * nw..(k + 1) * nw];
                        for (w, (wall, state)) in walls.iter().zip(ws).enumerate() {
                            let em = wall_moduli[w * nm + p.material[i]];
                            wall_contact(p, i, wall, em, law, dt, state);
                            force += state.force;
                            if state.overlap > 0.0 {
                                let lever = p.radius[i] - 0.5 * state.overlap;
                                let ft =
                                    state.force - state.normal * state.force.dot(&state.normal);
                                torque += state.normal.cross(&ft) * lever;
                            }
                        }
                    }
                    *load = Load { force, torque };
                }
            },
        );
    }
}

/// Evaluates one particle–wall contact into `state`.
#[inline]
fn wall_contact(
    p: &ParticleStore,
    i: usize,
    wall: &Wall,
    em: EffectiveModuli,
    law: &ContactLaw,
    dt: f64,
    state: &mut WallState,
) {
    let touch = wall.shape.touch(&p.position[i], p.radius[i]);
    let Some(touch) = touch.filter(|t| t.overlap > 0.0) else {
        state.force = Vector::zeros();
        state.overlap = touch.map_or(f64::NEG_INFINITY, |t| t.overlap);
        state.history = Vector::zeros();
        return;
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
    let history = (wall.friction > 0.0).then_some(&mut state.history);
    let f = law.evaluate(&pair, touch.overlap, &n, &v_rel, history, dt);
    state.force = f.total;
    state.normal = n;
    state.overlap = touch.overlap;
}

/// PFC local damping: each component of `f` loses α|f| in the direction of `v`.
#[inline]
fn local_damping(f: Vector, v: &Vector, alpha: f64) -> Vector {
    Vector::from_fn(|k, _| f[k] - alpha * f[k].abs() * sign(v[k]))
}

#[inline]
fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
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
        let nw = self.walls.len();
        for (k, s) in self.wall_state.iter().enumerate() {
            if s.overlap <= 0.0 {
                continue;
            }
            let i = k / nw;
            f(&ContactRecord {
                particle: i,
                partner: Partner::Wall(k % nw),
                point: p.position[i] + s.normal * (p.radius[i] - 0.5 * s.overlap),
                normal: s.normal,
                overlap: s.overlap,
                force: s.force,
            });
        }
    }
}
