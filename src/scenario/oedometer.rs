//! `kind: "oedometer"`: one-dimensional compression of crushable grains in a rigid
//! cylinder by a stress-controlled top platen (the paper's main simulation).

use super::common::{positive, Common};
use super::error::ScenarioError;
use crate::breakage::{BreakageConfig, Criterion, EarlyPass, Mechanism};
use crate::io::VtkEncoding;
use crate::material::Material;
use crate::strength::StrengthModel;
use crate::stress::Lever;
use serde::{Deserialize, Serialize};

/// Largest solid fraction of its cell that radius expansion can pack equal spheres to
/// (random close packing is about 0.64), for the count in the full cell and for the
/// cell `sample.initial_voids_ratio` shortens it to alike.
const MAX_SOLID_FRACTION: f64 = 0.6;

/// The cell: a rigid cylinder with a fixed bottom and a moving top platen.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OedometerGeometry {
    /// Inner diameter (m); the paper's is 30 mm.
    pub diameter: f64,
    /// Height of the cell in which the sample is prepared (m); the paper's is 7.0 mm.
    pub height: f64,
}

/// A size distribution by mass: log-normal with median `d50` and the spread that gives
/// the coefficient of uniformity `cu` = d60/d10, truncated to [`d_min`, `d_max`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Grading {
    /// Smallest diameter (m).
    pub d_min: f64,
    /// Largest diameter (m).
    pub d_max: f64,
    /// Median diameter by mass (m).
    pub d50: f64,
    /// Coefficient of uniformity d60/d10 (> 1).
    pub cu: f64,
}

/// The sample: `{ "count", "diameter" }` (monodisperse) or `{ "count", "grading" }`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SampleSpec {
    /// Number of particles.
    pub count: usize,
    /// Diameter of a monodisperse sample (m).
    #[serde(default)]
    pub diameter: Option<f64>,
    /// Grading of a polydisperse sample.
    #[serde(default)]
    pub grading: Option<Grading>,
    /// Friction during radius expansion (default 0).
    #[serde(default)]
    pub preparation_friction: f64,
    /// Voids ratio at which radius expansion ends (the paper's Table 1 gives 0.82); the
    /// cell is shortened to give it. Default: expand to fill `oedometer.height`. Equal
    /// spheres must not fill more than 60 % of that cell (e ≥ 0.667); any sample is refused
    /// at preparation if expansion leaves its grains overlapping by more than 5 % of
    /// their radius on average. Seating lets the locked-in forces out, so the sample
    /// comes to rest looser than this (`summary.json`'s `initial_voids_ratio`).
    #[serde(default)]
    pub initial_voids_ratio: Option<f64>,
    /// Voids ratio to compact the seated sample to. Radius expansion and seating with
    /// the loading friction come to rest near e = 0.84 in the paper's cell (620 grains
    /// of 2 mm, 30 mm across), above its Table 1's 0.82, whatever voids ratio the cell
    /// was shortened to (0.78–0.82 all seat at 0.838–0.841): a tighter cell only locks
    /// forces in, which the seating lets out. With this set, the platen is first seated
    /// with frictionless grains, which slide into the voids under the seating stress,
    /// until e falls to this value, and only then is the loading friction switched on.
    /// It must lie between where the frictionless packing jams (e = 0.807 in the paper's
    /// cell) and where it first carries the seating stress. The frictional seating that
    /// follows compacts the packing a little further, the more the further from jamming:
    /// asked for 0.82, seeds 1–5 seat at 0.8145–0.8198. Default: no compaction.
    pub seated_voids_ratio: Option<f64>,
}

/// `breakage`: when and how particles break.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BreakageSpec {
    /// Failure criterion (default: octahedral shear stress).
    #[serde(default)]
    pub criterion: Criterion,
    /// Fragments per breakage: 2, 3 or 4 (default 2).
    #[serde(default = "default_fragments")]
    pub fragments: u32,
    /// Simulated time between breakage passes (s); the paper's 0.003 s by default.
    #[serde(default = "default_interval")]
    pub interval: f64,
    /// Run a pass before `interval` is over once the packing is static
    /// ([`EarlyPass`]): `{"unbalanced_force_ratio": R, "min_interval": T}`. Absent or
    /// null (default): every pass after exactly `interval`, as the paper does.
    #[serde(default)]
    pub early_pass: Option<EarlyPass>,
    /// Time over which the force between sibling fragments ramps up (s); 0 releases
    /// the overlap at once, as in the paper.
    #[serde(default)]
    pub release_time: f64,
    /// Scale the sibling force so that the energy of the fragments' initial overlap does
    /// not exceed the energy the parent stored in its contacts (default false: the
    /// paper's full overlap force).
    #[serde(default)]
    pub energy_cap: bool,
    /// Test a fragment for breakage only once its overlap with every sibling is below
    /// this fraction of its radius ([`BreakageConfig::release_overlap`]); absent or
    /// null tests every particle at every pass, as the paper does.
    #[serde(default)]
    pub release_overlap: Option<f64>,
    /// Where contact forces act in the particles' stress tensors: `"surface"` (default,
    /// r from the centre) or `"mid_overlap"` (the paper's PFC3D contact point, the middle
    /// of the overlap, max(r − δ/2, 0)).
    #[serde(default)]
    pub lever: Lever,
}

fn default_fragments() -> u32 {
    2
}
fn default_interval() -> f64 {
    0.003
}

/// `breakage.early_pass` must have a positive ratio and a positive `min_interval`
/// shorter than `interval`, or passes could never run early.
fn check_early_pass(early: EarlyPass, interval: f64) -> Result<(), ScenarioError> {
    positive(
        "breakage.early_pass.unbalanced_force_ratio",
        early.unbalanced_force_ratio,
    )?;
    positive("breakage.early_pass.min_interval", early.min_interval)?;
    if early.min_interval >= interval {
        return Err(ScenarioError::invalid(
            "breakage.early_pass.min_interval",
            format!(
                "must be shorter than breakage.interval ({interval} s), got {} s",
                early.min_interval
            ),
        ));
    }
    Ok(())
}

/// `loading`: stress-controlled compression in increments.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoadingSpec {
    /// Stress increment between recorded levels (Pa); the paper's is 1 MPa.
    pub increment: f64,
    /// Last level (Pa).
    pub max_stress: f64,
    /// Cap on the platen speed (m/s); the paper's is 0.1 m/s.
    #[serde(default = "default_speed")]
    pub max_platen_speed: f64,
    /// Whether to unload in the same increments after `max_stress`.
    #[serde(default)]
    pub unload: bool,
    /// A level is reached when |σ/σ_target − 1| is below this (default 0.005).
    #[serde(default = "default_stress_tolerance")]
    pub stress_tolerance: f64,
    /// A level that has not settled after this many breakage passes is recorded anyway,
    /// flagged as not converged (default 400). Levels where grains keep breaking at
    /// every pass reach it; each pass costs `breakage.interval` of simulated time.
    #[serde(default = "default_max_passes")]
    pub max_passes: u32,
    /// Stop the run when a breakage pass carries the ratio of the largest to the
    /// smallest particle diameter past this (above the sample's own): the paper's stop,
    /// which it met past d_max/d_min = 1000 when its time step became unsustainable
    /// (discussion of Fig. 5). The level is recorded as not settled and the run ends,
    /// `halted` in its summary. Absent (the default): never stop on size.
    #[serde(default)]
    pub halt_size_ratio: Option<f64>,
}

fn default_max_passes() -> u32 {
    400
}

fn default_speed() -> f64 {
    0.1
}
fn default_stress_tolerance() -> f64 {
    0.005
}

/// `output`: what to write besides the contract's files.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// Vertical stresses (Pa) at which to write the pictures of a level: the ParaView
    /// frames (feature `vtk`) and the section through the cell's axis and the side view
    /// (feature `plot`); the first and last levels are always written.
    #[serde(default)]
    pub vtk_stresses: Vec<f64>,
    /// Whether each frame also writes the contact network (`contacts_*.vtk`, a line
    /// per contact with its forces; about twice the size of the particles' file).
    #[serde(default = "yes")]
    pub vtk_contacts: bool,
    /// How the frames' numbers are written: `"binary"` (the default, less than half the
    /// size) or `"ascii"`.
    #[serde(default)]
    pub vtk_encoding: VtkEncoding,
}

fn yes() -> bool {
    true
}

/// No frames besides the first and last levels', each with its contact network, in
/// binary.
impl Default for OutputSpec {
    fn default() -> Self {
        Self {
            vtk_stresses: Vec::new(),
            vtk_contacts: true,
            vtk_encoding: VtkEncoding::default(),
        }
    }
}

impl OutputSpec {
    /// Whether the level `level` (from 0) of `levels`, at the stress `target` (Pa),
    /// writes its pictures: the first and the last always, the others if
    /// `vtk_stresses` asks for them.
    pub fn wants_frame(&self, level: usize, levels: usize, target: f64) -> bool {
        level == 0
            || level + 1 == levels
            || self
                .vtk_stresses
                .iter()
                .any(|s| (s / target - 1.0).abs() < 1e-6)
    }
}

/// The fields specific to an oedometer scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OedometerSpec {
    /// The cell.
    pub oedometer: OedometerGeometry,
    /// The sample.
    pub sample: SampleSpec,
    /// The particles' material (default: the only one defined).
    #[serde(default)]
    pub material: Option<String>,
    /// Strength model.
    pub strength: StrengthModel,
    /// Breakage settings.
    pub breakage: BreakageSpec,
    /// Loading programme.
    pub loading: LoadingSpec,
    /// Extra outputs.
    #[serde(default)]
    pub output: OutputSpec,
}

/// A validated oedometer scenario.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct OedometerSetup {
    /// Material table.
    pub materials: Vec<Material>,
    /// Index of the particles' material.
    pub material: usize,
    /// The cell.
    pub geometry: OedometerGeometry,
    /// The sample.
    pub sample: SampleSpec,
    /// Strength model.
    pub strength: StrengthModel,
    /// Breakage pass settings.
    pub breakage: BreakageConfig,
    /// Sibling release time (s).
    pub release_time: f64,
    /// Energy-capped sibling release.
    pub energy_cap: bool,
    /// Loading programme.
    pub loading: LoadingSpec,
    /// Extra outputs.
    pub output: OutputSpec,
}

impl OedometerSpec {
    /// Validates against `common` and resolves names.
    pub fn setup(&self, common: &Common) -> Result<OedometerSetup, ScenarioError> {
        let g = &self.oedometer;
        positive("oedometer.diameter", g.diameter)?;
        positive("oedometer.height", g.height)?;
        let s = &self.sample;
        if s.count == 0 {
            return Err(ScenarioError::invalid(
                "sample.count",
                "at least one particle is required",
            ));
        }
        let largest = match (s.diameter, s.grading) {
            (Some(d), None) => {
                positive("sample.diameter", d)?;
                d
            }
            (None, Some(gr)) => {
                positive("sample.grading.d_min", gr.d_min)?;
                positive("sample.grading.d_max", gr.d_max)?;
                positive("sample.grading.d50", gr.d50)?;
                if !(gr.d_min < gr.d50 && gr.d50 < gr.d_max) {
                    return Err(ScenarioError::invalid(
                        "sample.grading",
                        "needs d_min < d50 < d_max",
                    ));
                }
                if !(gr.cu.is_finite() && gr.cu > 1.0) {
                    return Err(ScenarioError::invalid(
                        "sample.grading.cu",
                        format!("must be > 1, got {}", gr.cu),
                    ));
                }
                gr.d_max
            }
            _ => {
                return Err(ScenarioError::invalid(
                    "sample",
                    "give either \"diameter\" (monodisperse) or \"grading\", not both",
                ))
            }
        };
        if !(s.preparation_friction.is_finite() && s.preparation_friction >= 0.0) {
            return Err(ScenarioError::invalid(
                "sample.preparation_friction",
                "must be a finite number ≥ 0",
            ));
        }
        if let Some(e) = s.initial_voids_ratio {
            positive("sample.initial_voids_ratio", e)?;
        }
        if let Some(e) = s.seated_voids_ratio {
            positive("sample.seated_voids_ratio", e)?;
        }
        if largest >= g.diameter || largest >= g.height {
            return Err(ScenarioError::invalid(
                "sample",
                format!(
                    "particles of {largest} m do not fit in the {} × {} m cell",
                    g.diameter, g.height
                ),
            ));
        }
        let solid = s.count as f64 * std::f64::consts::PI / 6.0 * largest.powi(3);
        let cell = std::f64::consts::PI * 0.25 * g.diameter * g.diameter * g.height;
        let limit = 100.0 * MAX_SOLID_FRACTION;
        if s.grading.is_none() && solid > MAX_SOLID_FRACTION * cell {
            return Err(ScenarioError::invalid(
                "sample.count",
                format!(
                    "{} particles fill {:.0} % of the cell; more than {limit:.0} % cannot be packed",
                    s.count,
                    100.0 * solid / cell
                ),
            ));
        }
        // The cell radius expansion fills for it holds the grains at 1 / (1 + e).
        let too_dense = |e: &f64| s.grading.is_none() && 1.0 / (1.0 + e) > MAX_SOLID_FRACTION;
        if let Some(e) = s.initial_voids_ratio.filter(too_dense) {
            return Err(ScenarioError::invalid(
                "sample.initial_voids_ratio",
                format!(
                    "e = {e} packs equal spheres to {:.0} % of the cell; more than {limit:.0} % \
                     cannot be packed (e ≥ {:.3})",
                    100.0 / (1.0 + e),
                    1.0 / MAX_SOLID_FRACTION - 1.0
                ),
            ));
        }
        self.strength
            .check()
            .map_err(|(f, why)| ScenarioError::invalid(format!("strength.{f}"), why))?;
        let b = &self.breakage;
        let mechanism = Mechanism::from_count(b.fragments).ok_or_else(|| {
            ScenarioError::invalid(
                "breakage.fragments",
                format!("must be 2, 3 or 4, got {}", b.fragments),
            )
        })?;
        positive("breakage.interval", b.interval)?;
        if let Some(early) = b.early_pass {
            check_early_pass(early, b.interval)?;
        }
        if !(b.release_time.is_finite() && b.release_time >= 0.0) {
            return Err(ScenarioError::invalid(
                "breakage.release_time",
                "must be a finite number ≥ 0",
            ));
        }
        if let Some(f) = b.release_overlap {
            positive("breakage.release_overlap", f)?;
        }
        let l = &self.loading;
        positive("loading.increment", l.increment)?;
        positive("loading.max_stress", l.max_stress)?;
        positive("loading.max_platen_speed", l.max_platen_speed)?;
        positive("loading.stress_tolerance", l.stress_tolerance)?;
        if l.max_passes == 0 {
            return Err(ScenarioError::invalid(
                "loading.max_passes",
                "must be at least 1".to_string(),
            ));
        }
        if let Some(ratio) = l.halt_size_ratio {
            let initial = s.grading.map_or(1.0, |gr| gr.d_max / gr.d_min);
            if !(ratio.is_finite() && ratio > initial) {
                return Err(ScenarioError::invalid(
                    "loading.halt_size_ratio",
                    format!("must be a finite ratio above the sample's d_max/d_min of {initial}"),
                ));
            }
        }
        if l.max_stress < l.increment {
            return Err(ScenarioError::invalid(
                "loading.max_stress",
                "must be at least one increment",
            ));
        }
        let material = match &self.material {
            Some(name) => common.material_index(name, "material")?,
            None if common.materials.len() == 1 => 0,
            None => {
                return Err(ScenarioError::invalid(
                    "material",
                    "several materials are defined: name the particles' material",
                ))
            }
        };
        Ok(OedometerSetup {
            materials: common.material_table().0,
            material,
            geometry: *g,
            sample: *s,
            strength: self.strength,
            breakage: BreakageConfig {
                criterion: b.criterion,
                mechanism,
                interval: b.interval,
                early_pass: b.early_pass,
                release_overlap: b.release_overlap,
                lever: b.lever,
            },
            release_time: b.release_time,
            energy_cap: b.energy_cap,
            loading: *l,
            output: self.output.clone(),
        })
    }
}
