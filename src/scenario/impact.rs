//! `kind: "impact"`: a few spheres and walls with given initial velocities, run for a
//! fixed duration (contact benchmarks such as Chung & Ooi 2011).

use super::common::{finite_vector, non_negative, positive, Common};
use super::error::ScenarioError;
use crate::contact_law::hertz::HertzImpact;
use crate::material::{EffectiveModuli, Material, WallMaterial};
use crate::math::Vector;
use crate::neighbor::hgrid;
use crate::particles::Sphere;
use crate::walls::{Wall, WallShape};
use serde::{Deserialize, Serialize};

/// Largest overlap accepted between two input spheres, as a fraction of the smaller
/// radius: larger overlaps would release a spurious elastic energy at the first step.
pub const OVERLAP_TOLERANCE: f64 = 1e-3;

/// One input particle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParticleSpec {
    /// Material name.
    pub material: String,
    /// Radius (m).
    pub radius: f64,
    /// Centre (m).
    pub position: [f64; 3],
    /// Velocity (m/s).
    #[serde(default)]
    pub velocity: [f64; 3],
    /// Angular velocity (rad/s).
    #[serde(default)]
    pub angular_velocity: [f64; 3],
}

/// Wall geometry in a scenario file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum WallGeometrySpec {
    /// An infinite plane; `normal` points into the particles' side.
    Plane {
        /// A point on the plane (m).
        point: [f64; 3],
        /// Normal towards the particles (normalised on load).
        normal: [f64; 3],
        /// Material name or `"rigid"`.
        material: String,
        /// Wall friction (default: `friction.wall`).
        #[serde(default)]
        friction: Option<f64>,
        /// Prescribed velocity (m/s).
        #[serde(default)]
        velocity: [f64; 3],
    },
    /// A circular platen.
    Disk {
        /// Centre (m).
        centre: [f64; 3],
        /// Normal towards the particles.
        normal: [f64; 3],
        /// Radius (m).
        radius: f64,
        /// Material name or `"rigid"`.
        material: String,
        /// Wall friction (default: `friction.wall`).
        #[serde(default)]
        friction: Option<f64>,
        /// Prescribed velocity (m/s).
        #[serde(default)]
        velocity: [f64; 3],
    },
    /// The inside of a cylinder.
    Cylinder {
        /// A point on the axis (m).
        axis_point: [f64; 3],
        /// Axis direction.
        axis: [f64; 3],
        /// Inner radius (m).
        radius: f64,
        /// Material name or `"rigid"`.
        material: String,
        /// Wall friction (default: `friction.wall`).
        #[serde(default)]
        friction: Option<f64>,
        /// Prescribed velocity (m/s).
        #[serde(default)]
        velocity: [f64; 3],
    },
}

/// The fields specific to an impact scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ImpactSpec {
    /// Simulated time (s).
    pub duration: f64,
    /// The particles.
    pub particles: Vec<ParticleSpec>,
    /// The walls.
    #[serde(default)]
    pub walls: Vec<WallGeometrySpec>,
}

/// A validated impact scene, ready to build a solver from.
#[derive(Clone, Debug)]
pub struct ImpactSetup {
    /// Material table.
    pub materials: Vec<Material>,
    /// Spheres, in input order.
    pub spheres: Vec<Sphere>,
    /// Walls, in input order.
    pub walls: Vec<Wall>,
    /// Simulated time (s).
    pub duration: f64,
}

/// Largest closed-form peak overlap of an impact, as a fraction of the radius. Past it
/// the sphere's centre would reach its partner's surface, where no contact law here
/// holds: the 20 mm glass spheres of `impact_two_spheres.json`, sent at each other at
/// 3 × 10⁴ m/s with the file's step (δ_max = 17 r by the closed form), overlapped by
/// 1.5 r in the run and came apart through each other, and at 10⁹ m/s they passed
/// through each other without a contact; both runs had returned a summary.
const MAX_IMPACT_OVERLAP: f64 = 1.0;

impl ImpactSetup {
    /// The first sphere an impact could press in deeper than `MAX_IMPACT_OVERLAP` (1) of
    /// its radius, with the reason. For sphere i the closing speed is at most
    /// |vᵢ| + v_max, v_max the fastest sphere or wall, and its head-on impact on a rigid
    /// wall at that speed ([`HertzImpact`], its own mass and radius) gives the bound:
    /// an elastic partner at that speed is pressed in less. Gravity's later gain in
    /// speed is not counted; the scenes check at the end that no sphere lies wholly
    /// beyond a wall.
    pub fn too_deep_impact(&self) -> Option<(usize, String)> {
        let fastest = self
            .spheres
            .iter()
            .map(|s| s.velocity.norm())
            .chain(self.walls.iter().map(|w| w.velocity.norm()))
            .fold(0.0, f64::max);
        self.spheres.iter().enumerate().find_map(|(i, s)| {
            let v = s.velocity.norm() + fastest;
            if v == 0.0 {
                return None;
            }
            let material = &self.materials[s.material];
            let mass = material.sphere_mass(s.radius);
            let e_eff = EffectiveModuli::with_wall(material, &WallMaterial::Rigid).young;
            let depth = HertzImpact::new(mass, s.radius, e_eff, v).max_overlap / s.radius;
            (depth > MAX_IMPACT_OVERLAP).then(|| {
                (
                    i,
                    format!(
                        "an impact at up to {v:.3e} m/s would press the sphere in by {depth:.2} \
                         of its radius (Hertz: δ_max = (15 m v² / (16 E* √r))^{{2/5}}), beyond \
                         the {MAX_IMPACT_OVERLAP} r where its centre meets the partner's \
                         surface and no contact law here holds"
                    ),
                )
            })
        })
    }
}

fn unit(field: &str, v: &[f64; 3]) -> Result<Vector, ScenarioError> {
    finite_vector(field, v)?;
    let v = Vector::from(*v);
    let n = v.norm();
    if n == 0.0 {
        return Err(ScenarioError::invalid(field, "must not be the zero vector"));
    }
    Ok(v / n)
}

impl ImpactSpec {
    /// Validates against `common` and resolves names into a ready-to-run setup.
    pub fn setup(&self, common: &Common) -> Result<ImpactSetup, ScenarioError> {
        positive("duration", self.duration)?;
        if self.particles.is_empty() {
            return Err(ScenarioError::invalid(
                "particles",
                "at least one particle is required",
            ));
        }
        let (materials, _) = common.material_table();
        let spheres = self
            .particles
            .iter()
            .enumerate()
            .map(|(k, p)| {
                let f = |name: &str| format!("particles[{k}].{name}");
                positive(&f("radius"), p.radius)?;
                finite_vector(&f("position"), &p.position)?;
                finite_vector(&f("velocity"), &p.velocity)?;
                finite_vector(&f("angular_velocity"), &p.angular_velocity)?;
                Ok(Sphere {
                    position: p.position.into(),
                    velocity: p.velocity.into(),
                    angular_velocity: p.angular_velocity.into(),
                    radius: p.radius,
                    material: common.material_index(&p.material, &f("material"))?,
                })
            })
            .collect::<Result<Vec<_>, ScenarioError>>()?;
        check_overlaps(&spheres)?;
        let walls = self
            .walls
            .iter()
            .enumerate()
            .map(|(k, w)| wall_from_spec(k, w, common))
            .collect::<Result<Vec<_>, _>>()?;
        for (k, wall) in walls.iter().enumerate() {
            for (i, s) in spheres.iter().enumerate() {
                if !wall
                    .shape
                    .contains(&s.position, s.radius, OVERLAP_TOLERANCE * s.radius)
                {
                    return Err(ScenarioError::invalid(
                        format!("particles[{i}].position"),
                        format!("the particle lies on the wrong side of walls[{k}] or overlaps it"),
                    ));
                }
            }
        }
        let setup = ImpactSetup {
            materials,
            spheres,
            walls,
            duration: self.duration,
        };
        if let Some((i, why)) = setup.too_deep_impact() {
            return Err(ScenarioError::invalid(
                format!("particles[{i}].velocity"),
                why,
            ));
        }
        Ok(setup)
    }
}

/// Rejects input spheres that overlap by more than [`OVERLAP_TOLERANCE`] of the smaller
/// radius.
pub fn check_overlaps(spheres: &[Sphere]) -> Result<(), ScenarioError> {
    let x: Vec<Vector> = spheres.iter().map(|s| s.position).collect();
    let r: Vec<f64> = spheres.iter().map(|s| s.radius).collect();
    let mut pairs = Vec::new();
    hgrid::find_pairs(&x, &r, usize::MAX, &mut pairs);
    for [i, j] in pairs {
        let (i, j) = (i as usize, j as usize);
        let overlap = r[i] + r[j] - (x[i] - x[j]).norm();
        if overlap > OVERLAP_TOLERANCE * r[i].min(r[j]) {
            return Err(ScenarioError::invalid(
                format!("particles[{j}].position"),
                format!(
                    "overlaps particles[{i}] by {overlap:.3e} m, more than {OVERLAP_TOLERANCE} of the smaller radius"
                ),
            ));
        }
    }
    Ok(())
}

fn wall_from_spec(k: usize, w: &WallGeometrySpec, common: &Common) -> Result<Wall, ScenarioError> {
    let f = |name: &str| format!("walls[{k}].{name}");
    let (shape, material, friction, velocity) = match w {
        WallGeometrySpec::Plane {
            point,
            normal,
            material,
            friction,
            velocity,
        } => {
            finite_vector(&f("point"), point)?;
            let shape = WallShape::Plane {
                point: (*point).into(),
                normal: unit(&f("normal"), normal)?,
            };
            (shape, material, friction, velocity)
        }
        WallGeometrySpec::Disk {
            centre,
            normal,
            radius,
            material,
            friction,
            velocity,
        } => {
            finite_vector(&f("centre"), centre)?;
            positive(&f("radius"), *radius)?;
            let shape = WallShape::Disk {
                centre: (*centre).into(),
                normal: unit(&f("normal"), normal)?,
                radius: *radius,
            };
            (shape, material, friction, velocity)
        }
        WallGeometrySpec::Cylinder {
            axis_point,
            axis,
            radius,
            material,
            friction,
            velocity,
        } => {
            finite_vector(&f("axis_point"), axis_point)?;
            positive(&f("radius"), *radius)?;
            let shape = WallShape::Cylinder {
                axis_point: (*axis_point).into(),
                axis: unit(&f("axis"), axis)?,
                radius: *radius,
            };
            (shape, material, friction, velocity)
        }
    };
    finite_vector(&f("velocity"), velocity)?;
    let mu = friction.unwrap_or(common.friction.wall);
    non_negative(&f("friction"), mu)?;
    Ok(Wall::new(shape)
        .with_material(common.wall_material(material, &f("material"))?)
        .with_friction(mu)
        .with_velocity((*velocity).into()))
}
