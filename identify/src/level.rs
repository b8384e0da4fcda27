//! Level dependence: how each measured mode moves between tests of one structure at several
//! excitation levels.
//!
//! A linear structure has the same modes at every level; a structure with a nonlinear joint
//! does not: a clearance or a friction interface softens (the frequency falls) and dissipates
//! more (the damping rises) as the amplitude grows, a stiffening spring hardens. The tests are
//! taken in order of their level (the input's RMS). Each mode of the lowest level is followed
//! into every other level by the mode of that level that is nearest in frequency among those
//! within [`LEVEL_MATCH_F_REL`] and whose shape agrees (MAC at least [`LEVEL_MATCH_MAC`] over
//! the channels both shapes name); each mode of a level is used once. Between the lowest and
//! the highest level at which a mode is found, a change of its frequency or damping ratio by
//! more than [`LEVEL_SIGMA`] combined standard deviations gives a `level-dependent` warning
//! that says which way it moved.

use num_complex::Complex64;
use serde::{Deserialize, Serialize};

use crate::identification::{MeasuredModeResult, ShapeEntry};
use crate::poles::mac;

/// A mode is followed to a mode of another level within this relative frequency difference.
pub const LEVEL_MATCH_F_REL: f64 = 0.05;

/// ... and with at least this MAC between their shapes.
pub const LEVEL_MATCH_MAC: f64 = 0.8;

/// A change larger than this many combined standard deviations is level dependence.
pub const LEVEL_SIGMA: f64 = 3.0;

/// The measured modes of one test at one level.
#[derive(Debug, Clone, Copy)]
pub struct LevelModes<'a> {
    /// The test's display name.
    pub name: &'a str,
    /// Its excitation level (the input's RMS, in its unit).
    pub level: f64,
    /// Its measured modes.
    pub modes: &'a [MeasuredModeResult],
}

/// One mode at one level.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LevelPoint {
    /// The test's display name.
    pub experiment: String,
    /// The excitation level.
    pub level: f64,
    /// Natural frequency, Hz, and one standard deviation.
    pub f_hz: f64,
    /// One standard deviation of `f_hz`.
    pub f_std_hz: Option<f64>,
    /// Damping ratio.
    pub zeta: f64,
    /// One standard deviation of `zeta`.
    pub zeta_std: Option<f64>,
    /// The MAC of its shape with the mode's shape at the lowest level (1 there).
    pub mac: f64,
}

/// How a mode moved between the lowest and the highest level it was found at.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, strum::Display)]
#[serde(rename_all = "kebab-case")]
#[strum(serialize_all = "kebab-case")]
pub enum LevelTrend {
    /// The frequency falls with level.
    Softening,
    /// The frequency rises with level.
    Hardening,
    /// The damping ratio rises with level.
    MoreDampingWithLevel,
    /// The damping ratio falls with level.
    LessDampingWithLevel,
}

/// One mode followed across the levels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModeTrack {
    /// The mode's index at the lowest level.
    pub index: usize,
    /// Its values at each level it was found at, by increasing level.
    pub points: Vec<LevelPoint>,
    /// The frequency change from the lowest to the highest level, in combined standard
    /// deviations (`None` without two points or without standard deviations).
    pub f_change_sigma: Option<f64>,
    /// The damping change, likewise.
    pub zeta_change_sigma: Option<f64>,
    /// The changes beyond [`LEVEL_SIGMA`].
    pub trends: Vec<LevelTrend>,
}

impl ModeTrack {
    /// The `level-dependent` warning's message, when the mode moved.
    pub fn warning(&self) -> Option<String> {
        let (first, last) = (self.points.first()?, self.points.last()?);
        if self.trends.is_empty() {
            return None;
        }
        let trends: Vec<String> = self.trends.iter().map(|t| t.to_string()).collect();
        Some(format!(
            "mode {} ({:.4} Hz): {} from level {} (`{}`) to {} (`{}`): f {:.4} → {:.4} Hz \
             ({:+.1} σ), ζ {:.4} → {:.4} ({:+.1} σ); the structure is not linear there",
            self.index,
            first.f_hz,
            trends.join(", ").replace('-', " "),
            short(first.level),
            first.experiment,
            short(last.level),
            last.experiment,
            first.f_hz,
            last.f_hz,
            self.f_change_sigma.unwrap_or(f64::NAN),
            first.zeta,
            last.zeta,
            self.zeta_change_sigma.unwrap_or(f64::NAN),
        ))
    }
}

/// A level with four significant digits.
fn short(v: f64) -> String {
    format!("{v:.4}")
        .trim_end_matches('0')
        .trim_end_matches('.')
        .to_string()
}

/// Follows every mode of the lowest level through the others (see the module docs); empty
/// with fewer than two levels.
pub fn level_dependence(levels: &[LevelModes]) -> Vec<ModeTrack> {
    if levels.len() < 2 {
        return Vec::new();
    }
    let mut order: Vec<&LevelModes> = levels.iter().collect();
    order.sort_by(|a, b| a.level.total_cmp(&b.level));
    let base = order[0];
    let mut used: Vec<Vec<bool>> = order.iter().map(|l| vec![false; l.modes.len()]).collect();
    base.modes
        .iter()
        .map(|m| {
            let mut points = vec![point(base, m, 1.0)];
            for (li, l) in order.iter().enumerate().skip(1) {
                let best = l
                    .modes
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| !used[li][*j])
                    .filter(|(_, o)| ((o.f_hz - m.f_hz) / m.f_hz).abs() <= LEVEL_MATCH_F_REL)
                    .map(|(j, o)| (j, o, shape_mac(&m.shape, &o.shape)))
                    .filter(|(_, _, mac)| *mac >= LEVEL_MATCH_MAC)
                    .min_by(|a, b| {
                        (a.1.f_hz - m.f_hz)
                            .abs()
                            .total_cmp(&(b.1.f_hz - m.f_hz).abs())
                    });
                if let Some((j, o, mac)) = best {
                    used[li][j] = true;
                    points.push(point(l, o, mac));
                }
            }
            track(m.index, points)
        })
        .collect()
}

fn point(l: &LevelModes, m: &MeasuredModeResult, mac: f64) -> LevelPoint {
    LevelPoint {
        experiment: l.name.to_string(),
        level: l.level,
        f_hz: m.f_hz,
        f_std_hz: m.f_std_hz,
        zeta: m.zeta,
        zeta_std: m.zeta_std,
        mac,
    }
}

fn track(index: usize, points: Vec<LevelPoint>) -> ModeTrack {
    let change = |a: f64, sa: Option<f64>, b: f64, sb: Option<f64>| {
        let s = (sa? * sa? + sb? * sb?).sqrt();
        (s > 0.0).then(|| (b - a) / s)
    };
    let (f_change_sigma, zeta_change_sigma) = match (points.first(), points.last()) {
        (Some(a), Some(b)) if points.len() >= 2 => (
            change(a.f_hz, a.f_std_hz, b.f_hz, b.f_std_hz),
            change(a.zeta, a.zeta_std, b.zeta, b.zeta_std),
        ),
        _ => (None, None),
    };
    let mut trends = Vec::new();
    match f_change_sigma {
        Some(s) if s < -LEVEL_SIGMA => trends.push(LevelTrend::Softening),
        Some(s) if s > LEVEL_SIGMA => trends.push(LevelTrend::Hardening),
        _ => {}
    }
    match zeta_change_sigma {
        Some(s) if s > LEVEL_SIGMA => trends.push(LevelTrend::MoreDampingWithLevel),
        Some(s) if s < -LEVEL_SIGMA => trends.push(LevelTrend::LessDampingWithLevel),
        _ => {}
    }
    ModeTrack {
        index,
        points,
        f_change_sigma,
        zeta_change_sigma,
        trends,
    }
}

/// The MAC of two shapes over the channels both name (0 without a common channel).
fn shape_mac(a: &[ShapeEntry], b: &[ShapeEntry]) -> f64 {
    let (x, y): (Vec<Complex64>, Vec<Complex64>) = a
        .iter()
        .filter_map(|ea| {
            b.iter()
                .find(|eb| eb.channel == ea.channel)
                .map(|eb| (Complex64::new(ea.re, ea.im), Complex64::new(eb.re, eb.im)))
        })
        .unzip();
    mac(&x, &y)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mode(index: usize, f: f64, zeta: f64, shape: [f64; 3]) -> MeasuredModeResult {
        MeasuredModeResult {
            index,
            f_hz: f,
            f_std_hz: Some(0.002),
            zeta,
            zeta_std: Some(0.0002),
            band: None,
            stable_orders: 10,
            shape: ["a", "b", "c"]
                .iter()
                .zip(shape)
                .map(|(c, re)| ShapeEntry {
                    channel: c.to_string(),
                    re,
                    im: 0.0,
                })
                .collect(),
        }
    }

    #[test]
    fn a_softening_mode_is_warned_and_a_steady_one_is_not() {
        let low = [
            mode(1, 5.0, 0.010, [1.0, 0.5, 0.2]),
            mode(2, 7.3, 0.006, [0.3, 1.0, 0.9]),
        ];
        // Mode 2 falls by 0.05 Hz (18 σ) and its damping doubles; mode 1 moves by 0.5 σ.
        // Listed high level first: the levels are ordered by their value.
        let high = [
            mode(1, 5.0014, 0.0101, [1.0, 0.52, 0.2]),
            mode(2, 7.25, 0.012, [0.32, 1.0, 0.88]),
        ];
        let tracks = level_dependence(&[
            LevelModes {
                name: "high",
                level: 73.6,
                modes: &high,
            },
            LevelModes {
                name: "low",
                level: 36.8,
                modes: &low,
            },
        ]);
        assert_eq!(tracks.len(), 2);
        assert!(tracks[0].trends.is_empty() && tracks[0].warning().is_none());
        assert_eq!(tracks[0].points[0].experiment, "low");
        let t = &tracks[1];
        assert_eq!(
            t.trends,
            vec![LevelTrend::Softening, LevelTrend::MoreDampingWithLevel]
        );
        assert!((t.f_change_sigma.unwrap() + 0.05 / (0.002 * 2f64.sqrt())).abs() < 1e-9);
        let w = t.warning().unwrap();
        assert!(w.contains("softening, more damping with level"), "{w}");
        assert!(w.contains("36.8") && w.contains("73.6"), "{w}");
    }

    #[test]
    fn modes_are_matched_by_shape_not_by_index_or_nearness_alone() {
        // Two close modes whose order swaps at the higher level: each follows its shape.
        let low = [
            mode(1, 3.40, 0.02, [1.0, 0.9, 0.8]),
            mode(2, 3.90, 0.02, [1.0, -0.5, -0.6]),
        ];
        let high = [
            mode(1, 3.42, 0.02, [1.0, -0.5, -0.6]),
            mode(2, 3.88, 0.02, [1.0, 0.9, 0.8]),
        ];
        let tracks = level_dependence(&[
            LevelModes {
                name: "low",
                level: 1.0,
                modes: &low,
            },
            LevelModes {
                name: "high",
                level: 2.0,
                modes: &high,
            },
        ]);
        // 3.40 Hz's shape is at 3.88 Hz, which is 14 % away: not followed. 3.90's is at 3.42,
        // 12 % away: not followed either. Nothing is matched to the wrong shape.
        assert!(tracks.iter().all(|t| t.points.len() == 1), "{tracks:?}");
        // Within the frequency window the shape decides.
        let high = [
            mode(1, 3.41, 0.02, [1.0, -0.5, -0.6]),
            mode(2, 3.43, 0.02, [1.0, 0.9, 0.8]),
        ];
        let tracks = level_dependence(&[
            LevelModes {
                name: "low",
                level: 1.0,
                modes: &low[..1],
            },
            LevelModes {
                name: "high",
                level: 2.0,
                modes: &high,
            },
        ]);
        assert_eq!(tracks[0].points[1].f_hz, 3.43);
        assert!(
            level_dependence(&[LevelModes {
                name: "one",
                level: 1.0,
                modes: &low
            }])
            .is_empty()
        );
    }
}
