//! Stabilisation diagram and clustering of stable poles across orders.

use super::lscf::OrderPoles;
use super::{PolesConfig, StabilisationOrder, StabilisationPole, pole_f_zeta};
use num_complex::Complex64;

/// A cluster of stable poles across model orders.
pub(crate) struct Cluster {
    /// Median frequency in Hz.
    pub f_hz: f64,
    /// Median damping ratio.
    pub zeta: f64,
    /// Scaled median absolute deviation of the member frequencies.
    pub f_std: f64,
    /// Scaled median absolute deviation of the member damping ratios.
    pub zeta_std: f64,
    /// Members as (order, f_hz, zeta).
    pub members: Vec<(usize, f64, f64)>,
}

pub(crate) fn median(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

fn mad_std(v: &[f64]) -> f64 {
    let m = median(v);
    let d: Vec<f64> = v.iter().map(|x| (x - m).abs()).collect();
    1.4826 * median(&d)
}

impl Cluster {
    fn update(&mut self) {
        let f: Vec<f64> = self.members.iter().map(|m| m.1).collect();
        let z: Vec<f64> = self.members.iter().map(|m| m.2).collect();
        self.f_hz = median(&f);
        self.zeta = median(&z);
        self.f_std = mad_std(&f);
        self.zeta_std = mad_std(&z);
    }
}

/// A pole of one order, inside the band, with its shape.
struct Candidate<'a> {
    f: f64,
    z: f64,
    shape: &'a [Complex64],
}

/// The modal assurance criterion `|aᴴ b|² / (‖a‖² ‖b‖²)` of two complex shapes: 1 for shapes
/// equal up to a complex factor, 0 for orthogonal ones (and for a zero shape).
pub(crate) fn mac(a: &[Complex64], b: &[Complex64]) -> f64 {
    let ab: Complex64 = a.iter().zip(b).map(|(x, y)| x.conj() * y).sum();
    let aa: f64 = a.iter().map(|x| x.norm_sqr()).sum();
    let bb: f64 = b.iter().map(|x| x.norm_sqr()).sum();
    if aa > 0.0 && bb > 0.0 {
        ab.norm_sqr() / (aa * bb)
    } else {
        0.0
    }
}

/// Builds the stabilisation diagram and the clusters of poles stable in f, ζ and shape.
pub(crate) fn stabilise(
    orders: &[OrderPoles],
    band: (f64, f64),
    cfg: &PolesConfig,
) -> (Vec<StabilisationOrder>, Vec<Cluster>) {
    let mut diagram: Vec<StabilisationOrder> = Vec::with_capacity(orders.len());
    let mut prev: Vec<Candidate> = Vec::new();
    for op in orders {
        let mut cur: Vec<Candidate> = op
            .lambdas
            .iter()
            .zip(&op.shapes)
            .map(|(&l, shape)| {
                let (f, z) = pole_f_zeta(l);
                Candidate { f, z, shape }
            })
            .filter(|c| {
                c.f.is_finite()
                    && c.z.is_finite()
                    && c.f >= band.0
                    && c.f <= band.1
                    && c.z > 0.0
                    && c.z < cfg.zeta_max
            })
            .collect();
        cur.sort_by(|a, b| a.f.total_cmp(&b.f));
        let mut poles = Vec::with_capacity(cur.len());
        for c in &cur {
            let nearest = prev
                .iter()
                .min_by(|a, b| (a.f - c.f).abs().total_cmp(&(b.f - c.f).abs()));
            let (sf, sz, ss) = match nearest {
                Some(p) => (
                    (c.f - p.f).abs() / c.f < cfg.stable_df_rel,
                    (c.z - p.z).abs() / c.z < cfg.stable_dzeta_rel,
                    mac(c.shape, p.shape) >= cfg.stable_mac,
                ),
                None => (false, false, false),
            };
            poles.push(StabilisationPole {
                f_hz: c.f,
                zeta: c.z,
                stable_f: sf,
                stable_zeta: sz,
                stable_shape: ss,
            });
        }
        prev = cur;
        diagram.push(StabilisationOrder {
            order: op.order,
            band_hz: band,
            poles,
        });
    }
    let clusters = cluster(&diagram, cfg);
    (diagram, clusters)
}

/// Clusters the stable poles of the diagram across orders, from the highest order down: the
/// high orders hold the best estimates of the modes, and the low ones, where close modes are
/// still one pole, should not seed the clusters. Each cluster takes at most one pole per order,
/// the nearest in frequency of those within `cluster_df_rel` in f and `cluster_dzeta_rel` in ζ
/// of its median.
fn cluster(diagram: &[StabilisationOrder], cfg: &PolesConfig) -> Vec<Cluster> {
    let mut clusters: Vec<Cluster> = Vec::new();
    for op in diagram.iter().rev() {
        let mut taken = vec![false; clusters.len()];
        for p in op.poles.iter().filter(|p| p.is_stable()) {
            let (f, z) = (p.f_hz, p.zeta);
            let best = clusters
                .iter()
                .enumerate()
                .filter(|(i, c)| {
                    !taken[*i]
                        && (c.f_hz - f).abs() <= cfg.cluster_df_rel * f
                        && (c.zeta - z).abs() <= cfg.cluster_dzeta_rel * c.zeta
                })
                .min_by(|a, b| (a.1.f_hz - f).abs().total_cmp(&(b.1.f_hz - f).abs()))
                .map(|(i, _)| i);
            match best {
                Some(i) => {
                    clusters[i].members.push((op.order, f, z));
                    clusters[i].update();
                    taken[i] = true;
                }
                None => {
                    let mut c = Cluster {
                        f_hz: f,
                        zeta: z,
                        f_std: 0.0,
                        zeta_std: 0.0,
                        members: vec![(op.order, f, z)],
                    };
                    c.update();
                    clusters.push(c);
                    taken.push(true);
                }
            }
        }
    }
    clusters
}
