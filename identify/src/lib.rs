//! Physical models and modal analysis for `ident`: elements and materials, chains of masses,
//! explicit M/B/K models, the \[NASA\] and \[EIB\] seed models, continuous rods and strings, violin
//! coupling, damping devices, FRFs with parameter derivatives, and modes; and the identification
//! built on them: the model fit, nonparametric modes, violin matching and the violin couplings of
//! a refit, free-decay damping, simulation.
//!
//! # Conventions
//! - **Units.** SI inside chains and continuous models (kg, m, N/m, N·s/m; kg·m² and N·m/rad for
//!   the rotational directions). The \[NASA\] seed models keep the source's inch-pound-second units
//!   (masses W/g in lb·s²/in, g = 386.4 in/s²); every frequency is in Hz, every ω in rad/s.
//! - **Time dependence** e^{iωt}, s = iω. The dynamic stiffness is Z(ω) = −ω²M + iωB + K
//!   (+ iK_loss and frequency-dependent terms) and the response per unit input is X = Z⁻¹ r.
//! - **FRF layout.** `frf[output][frequency]` ([`Frf`]); for base input it is the
//!   transmissibility X/X_g (equal to the acceleration ratio), for force input the receptance.
//!   Attenuation is 20·log₁₀|H| dB. Phase is in radians.
//! - **Damping.** Viscous links use bᵢ = 2ζᵢ√(kᵢmᵢ) with mᵢ the body below link i; hysteretic
//!   links kᵢ(1 + iηᵢ). Modes report f = |ω_d|/2π and ζ = −σ/|s| for s = σ + iω_d.
//! - **Parameters** are addressed by name through [`Parameterized`] (`wire1.stiffness`,
//!   `wire1.damping_ratio`, `disk1.mass`, `violin.wire1.1.frequency`, `stiffness.scale`,
//!   `h_in`, …), so a fitter needs nothing specific to a model kind.
//!
//! # References
//! The formulas are those of `docs/physics.md`, which names its sources (its bibliography
//! defines the keys): chains, elements and materials (\[GRAIL\] ch. 2, App. A–E); continuous
//! rods, strings and violin modes (\[GRAIL\] ch. 3, App. G); the \[NASA\] suspension models;
//! the \[EIB\] inverted pendulum, sky-hook and shunt damping. Each item's documentation names
//! its section.
//!
//! # Example
//! One 3.35 kg disk on a 0.7 mm, 0.151 m steel wire (\[GRAIL\] ch. 4):
//! ```
//! use identify::{Body, ChainDef, ChainModel, Link, Material, Model, undamped_modes};
//!
//! let def = ChainDef {
//!     bodies: vec![Body::with_mass("disk1", 3.35)],
//!     links: vec![Link::wire("wire1", Material::steel(), 0.7e-3, 0.151, 1, 0.01)],
//!     ..Default::default()
//! };
//! let chain = ChainModel::new(def)?;
//! let modes = undamped_modes(&chain.mck()?)?;
//! assert!((modes[0].f_hz - 63.6).abs() < 0.2);
//! let h = chain.frf(&[10.0, 63.6, 500.0])?;
//! assert!(h[0][1].norm() > 10.0 && h[0][2].norm() < 0.05);
//! let links = chain.link_predictions(1)?;
//! assert!((links[0].violin_hz[0] - 346.5).abs() < 1.0);
//! # Ok::<(), identify::Error>(())
//! ```
#![deny(missing_docs)]

mod chain;
mod continuous;
mod decay;
mod devices;
mod element;
mod error;
mod fit;
mod identification;
mod level;
mod material;
mod mck;
mod model;
mod model_def;
mod modes;
mod params;
mod plan;
mod poles;
mod quantity;
mod roots;
mod seeds;
mod simulate;
#[cfg(test)]
mod testutil;
mod violin;
mod violin_match;
mod violin_model;

pub use chain::{
    Body, BodyShape, ChainDef, ChainModel, DampingKind, Link, LinkPrediction, PdControl,
};
pub use continuous::{
    LongitudinalRod, OptimumLength, OptimumLengthConfig, StringModel, alpha_tan_alpha_roots,
    lumped_rod, optimum_length,
};
pub use decay::{
    Damping, DecayAnalysis, DecayAnalysisConfig, DecayComponent, DecayError, DecayEstimate,
    DecayResult, DecayWarning, FreeDecay, FreeDecayWarning, MIN_SAMPLES_PER_PERIOD, ModeDecay,
    ModeSearchConfig, analyse_decay, analyse_free_decay, analyse_free_decays, decay_components,
    dominant_modes, half_amplitude_zeta, nasa_viscous_constant,
};
pub use devices::{ShuntDamper, Skyhook, optimum_resistance, optimum_shunt_damping_ratio};
pub use element::{
    Boundary, Direction, Element, area_moment, axial_stiffness, bending_stiffness, circle_area,
    load_sized_area, pendulum_stiffness, polar_moment, rubber_axial_stiffness,
    rubber_shear_stiffness, torsion_stiffness,
};
pub use error::{Error, Result};
pub use fit::{
    CORRELATION_LIMIT, ConsiderParam, FitChannel, FitConfig, FitData, FitError, FitParams,
    FitResult, FitResultOf, FitStart, FitWarning, FittedParam, IDENTIFIED_MAX_REL_STD,
    LARGE_REDUCED_CHI2, LOW_COHERENCE, MeasuredMode, ModeMatch, Tolerances, Weighting, fit_model,
};
pub use identification::{
    ChannelSynthesis, FIT_COHERENCE_MIN, FitParamResult, FitSummary, Identification,
    IdentificationWarning, LinkResult, MAX_UNEXPLAINED, MODE_COHERENCE_LINES, MODE_MATCH,
    MeasuredModeResult, ModalSynthesis, ModeResult, REJECT_REDUCED_CHI2, ShapeEntry,
    VIOLIN_FALSE_ALARM, VIOLIN_GUARD, VIOLIN_ORDERS, VIOLIN_SAME_PEAK, ViolinResult,
    attachment_stiffness, identify, identify_model_free, line_omegas, synthesis_agreement,
};
pub use level::{
    LEVEL_MATCH_F_REL, LEVEL_MATCH_MAC, LEVEL_SIGMA, LEVEL_STEP, LevelModes, LevelPoint,
    LevelSeries, LevelTrend, ModeTrack, RunExcitation, SAME_BAND_OVERLAP, level_dependence,
    level_series, level_study,
};
pub use material::Material;
pub use mck::{DynamicSystem, Input, Mck, MckModel};
pub use model::{Frf, Model, steady, window_omega};
pub use model_def::{BuiltModel, ModelDef, ModelKind};
pub use modes::{LocusPoint, Mode, damped_modes, full_system_mode, root_locus, undamped_modes};
/// The matrix and vector types of [`Mck`] (nalgebra), so that users need not depend on it.
pub use nalgebra::{DMatrix, DVector};
pub use params::Parameterized;
pub use plan::{
    AmplitudeLimit, BandDesign, BandExcitation, Cluster, DETECTION_PROBABILITY, DesignConfig,
    ExcitationKind, FIT_UNCERTAINTY_SIGMAS, LimitSegment, MIN_FIT_UNCERTAINTY, PlanInputs,
    PlanSetting, PlanTargets, PlannedTest, PlannedViolin, Prior, PriorSource, Resonance,
    ResonanceKind, SearchConfig, ShakerLimits, TargetKind, TargetValue, TestPlan, ViolinAssumption,
    ViolinCheck, plan_periods, plan_test, predicted_measurement, predicted_run, round_period,
    round_sample_rate,
};
pub use poles::{
    LineNoise, LscfWeighting, ModalEstimate, Peak, PhysicalPole, PoleSegment, PolesConfig,
    PolesError, PolesWarning, ResidueFit, SEGMENT_LINES_PER_ORDER, SEGMENT_RATIO,
    StabilisationOrder, StabilisationPole, estimate_poles, estimate_poles_over,
    estimate_poles_segmented, fit_residues, nearest_segment, peak_pick,
};
pub use quantity::{ChannelMap, Quantity, channel_frfs};
pub use roots::{brent_root, golden_section_min};
pub use seeds::{
    CartPendulum, InvertedPendulum, ModelUnits, NasaLateral2Dof, NasaLateral3Dof, NasaZeroG2Dof,
    ParamRange, SeedDef, SeedKind, SeedParam, ZeroSpringRate, ZeroSpringTuning,
};
pub use simulate::{
    ChannelSource, Decay, DecayConfig, Hold, LinkTruth, MAX_RUN_SAMPLES, Measured, ModeTruth,
    Release, SWEEP_TAIL_TIME_CONSTANTS, Sensor, SimExcitation, SteadyState, Truth, TruthSpec,
    ViolinDraw, ViolinTruth, ViolinTruthSpec, decay_time_s, drawn_delays, free_decay, measure,
    simulate_run, steady_state, true_model,
};
pub use violin::{ViolinCoupling, ViolinMode, ViolinParam};
pub use violin_match::{
    UnexplainedPeak, ViolinConfig, ViolinMatch, ViolinReport, detection_threshold, match_violin,
};
pub use violin_model::{ViolinModelConfig, WireViolin, violin_couplings};
