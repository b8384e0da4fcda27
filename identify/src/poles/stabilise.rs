//! Stabilisation diagram and clustering of stable poles across orders.

use super::lscf::OrderPoles;
use super::{PolesConfig, StabilisationOrder, StabilisationPole, pole_f_zeta};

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

/// Builds the stabilisation diagram and the clusters of poles stable in f and ζ.
pub(crate) fn stabilise(
    orders: &[OrderPoles],
    band: (f64, f64),
    cfg: &PolesConfig,
) -> (Vec<StabilisationOrder>, Vec<Cluster>) {
    let mut diagram: Vec<StabilisationOrder> = Vec::with_capacity(orders.len());
    let mut prev: Vec<(f64, f64)> = Vec::new();
    let mut clusters: Vec<Cluster> = Vec::new();
    for op in orders {
        let mut cur: Vec<(f64, f64)> = op
            .lambdas
            .iter()
            .map(|&l| pole_f_zeta(l))
            .filter(|&(f, z)| {
                f.is_finite()
                    && z.is_finite()
                    && f >= band.0
                    && f <= band.1
                    && z > 0.0
                    && z < cfg.zeta_max
            })
            .collect();
        cur.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut poles = Vec::with_capacity(cur.len());
        for &(f, z) in &cur {
            let nearest = prev
                .iter()
                .min_by(|a, b| (a.0 - f).abs().total_cmp(&(b.0 - f).abs()));
            let (sf, sz) = match nearest {
                Some(&(fp, zp)) => (
                    (f - fp).abs() / f < cfg.stable_df_rel,
                    (z - zp).abs() / z < cfg.stable_dzeta_rel,
                ),
                None => (false, false),
            };
            poles.push(StabilisationPole {
                f_hz: f,
                zeta: z,
                stable_f: sf,
                stable_zeta: sz,
            });
        }
        // Clustering: each cluster takes at most one pole of this order, the nearest one.
        let stable: Vec<(f64, f64)> = poles
            .iter()
            .filter(|p| p.stable_f && p.stable_zeta)
            .map(|p| (p.f_hz, p.zeta))
            .collect();
        let mut taken = vec![false; clusters.len()];
        for &(f, z) in &stable {
            let best = clusters
                .iter()
                .enumerate()
                .filter(|(i, c)| !taken[*i] && (c.f_hz - f).abs() <= cfg.cluster_df_rel * f)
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
        prev = cur;
        diagram.push(StabilisationOrder {
            order: op.order,
            band_hz: band,
            poles,
        });
    }
    (diagram, clusters)
}
