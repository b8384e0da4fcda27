use super::*;
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Relative frequency tolerance of the recovered modes.
const F_REL_TOL: f64 = 1e-3;
/// Relative damping tolerance of the recovered modes.
const ZETA_REL_TOL: f64 = 0.05;

fn assert_f_close(got: f64, truth: f64, what: &str) {
    let rel = (got - truth).abs() / truth;
    assert!(
        rel <= F_REL_TOL,
        "{what}: f = {got} Hz, truth {truth} Hz, relative error {rel:.2e} > {F_REL_TOL:.0e}"
    );
}

fn assert_zeta_close(got: f64, truth: f64, what: &str) {
    let rel = (got - truth).abs() / truth;
    assert!(
        rel <= ZETA_REL_TOL,
        "{what}: zeta = {got}, truth {truth}, relative error {rel:.3} > {ZETA_REL_TOL}"
    );
}

/// A linear system `M ẍ + C ẋ + K x = C_g ẋ_g + K_g x_g` with modal damping.
struct System {
    m: DMatrix<f64>,
    k: DMatrix<f64>,
    c: DMatrix<f64>,
    kg: DVector<f64>,
    cg: DVector<f64>,
    /// True damped frequencies (Hz) and damping ratios, ascending.
    modes: Vec<(f64, f64)>,
    /// Mass-normalised mode shapes (columns), same order.
    phi: DMatrix<f64>,
}

/// Builds `C = M Φ diag(2 ζ_r ω_r) Φᵀ M` so that mode `r` has exactly the damping ratio `zeta[r]`.
fn modal_system(
    m: DMatrix<f64>,
    k: DMatrix<f64>,
    zeta: &[f64],
) -> (DMatrix<f64>, DMatrix<f64>, Vec<(f64, f64)>) {
    let l = m.clone().cholesky().expect("M positive definite").l();
    let li = l.clone().try_inverse().unwrap();
    let a = &li * &k * li.transpose();
    let eig = a.symmetric_eigen();
    let mut idx: Vec<usize> = (0..eig.eigenvalues.len()).collect();
    idx.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
    let n = idx.len();
    let mut phi = DMatrix::<f64>::zeros(n, n);
    let mut modes = Vec::new();
    let mut d = DMatrix::<f64>::zeros(n, n);
    for (r, &i) in idx.iter().enumerate() {
        let q = eig.eigenvectors.column(i);
        let p = li.transpose() * q;
        phi.set_column(r, &p);
        let wn = eig.eigenvalues[i].sqrt();
        d[(r, r)] = 2.0 * zeta[r] * wn;
        let wd = wn * (1.0 - zeta[r] * zeta[r]).sqrt();
        modes.push((wd / (2.0 * std::f64::consts::PI), zeta[r]));
    }
    let c = &m * &phi * d * phi.transpose() * &m;
    (c, phi, modes)
}

fn three_dof_chain() -> System {
    three_dof_chain_with(&[0.01, 0.005, 0.003])
}

fn three_dof_chain_with(zeta: &[f64]) -> System {
    let (m1, m2, m3) = (3.35, 3.35, 15.88);
    let (k1, k2, k3) = (5.68e5, 1.104e6, 2.452e5);
    let m = DMatrix::from_diagonal(&DVector::from_vec(vec![m1, m2, m3]));
    let k = DMatrix::from_row_slice(3, 3, &[k1 + k2, -k2, 0.0, -k2, k2 + k3, -k3, 0.0, -k3, k3]);
    let (c, phi, modes) = modal_system(m.clone(), k.clone(), zeta);
    // Base excitation: K_g = K·1, C_g = C·1 (relative motion in every link).
    let ones = DVector::from_element(3, 1.0);
    let kg = &k * &ones;
    let cg = &c * &ones;
    System {
        m,
        k,
        c,
        kg,
        cg,
        modes,
        phi,
    }
}

fn zero_g_two_dof() -> System {
    // [NASA] 2-DOF zero-g model (docs/physics.md, "NASA lateral and torsion models"), force on the first dof.
    let g = 386.4;
    let mm = 99.48 / g;
    let it = (1777.0 + 338.0) / g;
    let (b, kx, kt) = (3.0, 0.756, 194.5);
    let m = DMatrix::from_row_slice(
        2,
        2,
        &[
            mm + it / (b * b),
            -it / (b * b),
            -it / (b * b),
            it / (b * b),
        ],
    );
    let k = DMatrix::from_row_slice(
        2,
        2,
        &[
            kt / (b * b),
            -kt / (b * b),
            -kt / (b * b),
            kx + kt / (b * b),
        ],
    );
    let (c, phi, modes) = modal_system(m.clone(), k.clone(), &[0.02, 0.01]);
    let kg = DVector::from_vec(vec![1.0, 0.0]);
    let cg = DVector::zeros(2);
    System {
        m,
        k,
        c,
        kg,
        cg,
        modes,
        phi,
    }
}

/// `H(ω) = (K − ω²M + iωC)⁻¹ (K_g + iωC_g)`, one vector per output dof.
fn frf(sys: &System, f_hz: &[f64], outputs: &[usize]) -> Vec<Vec<Complex64>> {
    let n = sys.m.nrows();
    let mut out = vec![Vec::with_capacity(f_hz.len()); outputs.len()];
    for &f in f_hz {
        let w = 2.0 * std::f64::consts::PI * f;
        let z = DMatrix::from_fn(n, n, |i, j| {
            Complex64::new(sys.k[(i, j)] - w * w * sys.m[(i, j)], w * sys.c[(i, j)])
        });
        let rhs = DVector::from_fn(n, |i, _| Complex64::new(sys.kg[i], w * sys.cg[i]));
        let x = z.lu().solve(&rhs).expect("regular");
        for (o, &d) in outputs.iter().enumerate() {
            out[o].push(x[d]);
        }
    }
    out
}

/// Adds complex Gaussian noise of RMS `rel · |H|` to every line (40 dB SNR for `rel = 0.01`) and
/// returns the noisy FRFs with the weights `1/σ`.
fn add_noise(h: &[Vec<Complex64>], rel: f64, seed: u64) -> (Vec<Vec<Complex64>>, Vec<Vec<f64>>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut noisy = Vec::new();
    let mut weights = Vec::new();
    for ho in h {
        let mut n = Vec::new();
        let mut w = Vec::new();
        for v in ho {
            let a: f64 = StandardNormal.sample(&mut rng);
            let b: f64 = StandardNormal.sample(&mut rng);
            let s = rel * v.norm();
            n.push(v + Complex64::new(a, b) * (s / 2f64.sqrt()));
            w.push(1.0 / s);
        }
        noisy.push(n);
        weights.push(w);
    }
    (noisy, weights)
}

fn grid(lo: f64, hi: f64, df: f64) -> Vec<f64> {
    let n = ((hi - lo) / df).round() as usize;
    (0..=n).map(|i| lo + i as f64 * df).collect()
}

fn refs<T>(v: &[Vec<T>]) -> Vec<&[T]> {
    v.iter().map(|x| x.as_slice()).collect()
}

/// Every true mode in the band is matched by exactly one estimated pole, and no other pole is
/// reported.
fn check_modes(est: &ModalEstimate, truth: &[(f64, f64)], label: &str) {
    assert_eq!(
        est.poles.len(),
        truth.len(),
        "{label}: expected {} poles, got {:?}",
        truth.len(),
        est.poles
            .iter()
            .map(|p| (p.f_hz, p.zeta))
            .collect::<Vec<_>>()
    );
    for (p, &(f, z)) in est.poles.iter().zip(truth) {
        assert_f_close(p.f_hz, f, label);
        assert_zeta_close(p.zeta, z, label);
    }
}

#[test]
fn noise_free_three_dof_is_exact() {
    let sys = three_dof_chain();
    let f = grid(5.0, 400.0, 0.125);
    let h = frf(&sys, &f, &[0, 1, 2]);
    let est = estimate_poles(&f, &refs(&h), None, &PolesConfig::default()).unwrap();
    assert_eq!(est.poles.len(), 3, "{:?}", est.poles);
    for (p, &(ft, zt)) in est.poles.iter().zip(&sys.modes) {
        assert!((p.f_hz - ft).abs() / ft < 1e-7, "{} vs {}", p.f_hz, ft);
        assert!((p.zeta - zt).abs() / zt < 1e-5, "{} vs {}", p.zeta, zt);
    }
    assert!(
        est.reconstruction_error.iter().all(|&e| e < 1e-6),
        "{:?}",
        est.reconstruction_error
    );
}

#[test]
fn three_dof_chain_with_noise() {
    let sys = three_dof_chain();
    let f = grid(5.0, 400.0, 0.125);
    let h = frf(&sys, &f, &[0, 1, 2]);
    let (noisy, w) = add_noise(&h, 0.01, 11);
    let cfg = PolesConfig {
        band_hz: Some((5.0, 400.0)),
        ..PolesConfig::default()
    };
    let est = estimate_poles(&f, &refs(&noisy), Some(&refs(&w)), &cfg).unwrap();
    check_modes(&est, &sys.modes, "3-dof, 40 dB");
    for p in &est.poles {
        assert!(p.f_std.is_some() && p.zeta_std.is_some());
    }
    assert!(
        est.reconstruction_error.iter().all(|&e| e < 0.05),
        "{:?}",
        est.reconstruction_error
    );
}

#[test]
fn three_dof_chain_unweighted() {
    let sys = three_dof_chain();
    let f = grid(5.0, 400.0, 0.125);
    let h = frf(&sys, &f, &[0, 1, 2]);
    let (noisy, _) = add_noise(&h, 0.01, 12);
    let est = estimate_poles(&f, &refs(&noisy), None, &PolesConfig::default()).unwrap();
    check_modes(&est, &sys.modes, "3-dof, 40 dB, unweighted");
}

#[test]
fn two_outputs_share_poles_and_give_mode_shapes() {
    let sys = three_dof_chain();
    let f = grid(5.0, 400.0, 0.125);
    let h = frf(&sys, &f, &[0, 2]);
    let (noisy, w) = add_noise(&h, 0.01, 13);
    let est = estimate_poles(&f, &refs(&noisy), Some(&refs(&w)), &PolesConfig::default()).unwrap();
    check_modes(&est, &sys.modes, "3-dof, outputs 1 and 3");
    // The residue ratio between two outputs is the ratio of the mode-shape entries.
    for (r, p) in est.poles.iter().enumerate() {
        let ratio = p.residues[0] / p.residues[1];
        let truth = sys.phi[(0, r)] / sys.phi[(2, r)];
        assert!(
            (ratio.re - truth).abs() < 0.02 * truth.abs() && ratio.im.abs() < 0.02 * truth.abs(),
            "mode {r}: residue ratio {ratio}, mode-shape ratio {truth}"
        );
    }
}

#[test]
fn low_frequency_modes_on_a_low_band() {
    let sys = zero_g_two_dof();
    assert!((sys.modes[0].0 - 0.2677).abs() < 2e-3 && (sys.modes[1].0 - 0.9666).abs() < 2e-3);
    let f = grid(0.05, 5.0, 0.005);
    let h = frf(&sys, &f, &[0, 1]);
    let (noisy, w) = add_noise(&h, 0.01, 21);
    let cfg = PolesConfig {
        band_hz: Some((0.05, 5.0)),
        ..PolesConfig::default()
    };
    let est = estimate_poles(&f, &refs(&noisy), Some(&refs(&w)), &cfg).unwrap();
    check_modes(&est, &sys.modes, "2-dof, 0.05-5 Hz");
}

#[test]
fn noise_only_gives_no_pole() {
    let f = grid(5.0, 400.0, 0.125);
    for seed in 0..6 {
        let mut rng = ChaCha8Rng::seed_from_u64(100 + seed);
        let h: Vec<Vec<Complex64>> = (0..2)
            .map(|_| {
                f.iter()
                    .map(|_| {
                        let a: f64 = StandardNormal.sample(&mut rng);
                        let b: f64 = StandardNormal.sample(&mut rng);
                        Complex64::new(a, b)
                    })
                    .collect()
            })
            .collect();
        let est = estimate_poles(&f, &refs(&h), None, &PolesConfig::default()).unwrap();
        assert!(
            est.poles.is_empty(),
            "seed {seed}: poles from noise {:?}",
            est.poles
                .iter()
                .map(|p| (p.f_hz, p.zeta, p.stable_fraction))
                .collect::<Vec<_>>()
        );
        // Either nothing was stable, or what was is too weak to be a mode, and the warnings say
        // which.
        assert!(
            est.warnings
                .iter()
                .any(|w| w.code == "no-stable-pole" || w.code == "weak-pole"),
            "seed {seed}: {:?}",
            est.warnings
        );
    }
}

#[test]
fn stabilisation_diagram_has_every_order() {
    let sys = three_dof_chain();
    let f = grid(5.0, 400.0, 0.125);
    let h = frf(&sys, &f, &[2]);
    let cfg = PolesConfig {
        min_order: 4,
        max_order: 20,
        order_step: 2,
        ..PolesConfig::default()
    };
    let est = estimate_poles(&f, &refs(&h), None, &cfg).unwrap();
    let orders: Vec<usize> = est.stabilisation.iter().map(|o| o.order).collect();
    assert_eq!(orders, (4..=20).step_by(2).collect::<Vec<_>>());
    // From order 10 on every true mode appears stable in f and zeta.
    for o in est.stabilisation.iter().filter(|o| o.order >= 10) {
        for &(ft, _) in &sys.modes {
            assert!(
                o.poles
                    .iter()
                    .any(|p| (p.f_hz - ft).abs() < 1e-3 * ft && p.stable_f && p.stable_zeta),
                "order {}: mode {ft} Hz not stable",
                o.order
            );
        }
    }
}

/// Orders beyond what the data determine end the sweep instead of failing the estimate: a band
/// far from 0 Hz (60–400 Hz) covers only part of the unit circle, so the Toeplitz normal matrices
/// of the high orders are numerically singular; swept up to the highest order its lines allow,
/// the estimate still gives the modes in the band from the orders below.
#[test]
fn singular_high_orders_end_the_sweep() {
    let sys = three_dof_chain();
    let f = grid(60.0, 400.0, 1.0);
    let h = frf(&sys, &f, &[0, 1, 2]);
    let cfg = PolesConfig {
        max_order: (f.len() - 2) & !1,
        ..PolesConfig::default()
    };
    let est = estimate_poles(&f, &refs(&h), None, &cfg).unwrap();
    let last = est.stabilisation.last().map_or(0, |o| o.order);
    assert!(
        last >= 10 && last < cfg.max_order,
        "the sweep ends below the highest order ({last} of {})",
        cfg.max_order
    );
    let in_band: Vec<f64> = sys
        .modes
        .iter()
        .map(|m| m.0)
        .filter(|&f| f > 60.0 && f < 400.0)
        .collect();
    assert!(!in_band.is_empty());
    assert_eq!(est.poles.len(), in_band.len(), "{:?}", est.poles);
    // The ill-conditioned high orders cost accuracy (the default orders give 1e-7 on noise-free
    // data, `noise_free_three_dof_is_exact`); 1e-4 still tells the mode.
    for (p, &ft) in est.poles.iter().zip(&in_band) {
        assert!((p.f_hz - ft).abs() / ft < 1e-4, "{} vs {}", p.f_hz, ft);
    }
}

#[test]
fn peak_pick_finds_the_resonances() {
    let sys = three_dof_chain();
    let f = grid(5.0, 400.0, 0.125);
    let h = frf(&sys, &f, &[0, 1, 2]);
    let peaks = peak_pick(&f, &refs(&h), 6.0);
    assert_eq!(peaks.len(), 3, "{peaks:?}");
    for (p, &(ft, _)) in peaks.iter().zip(&sys.modes) {
        // Parabolic interpolation: within a small fraction of the 0.125 Hz line spacing.
        assert!(
            (p.f_hz - ft).abs() < 0.05,
            "peak {} Hz vs mode {ft} Hz",
            p.f_hz
        );
    }
}

#[test]
fn invalid_inputs_are_errors() {
    let f = vec![1.0, 2.0, 2.0];
    let h = vec![Complex64::new(1.0, 0.0); 3];
    assert!(matches!(
        estimate_poles(&f, &[&h], None, &PolesConfig::default()),
        Err(PolesError::BadGrid { line: 2, .. })
    ));
    let f = grid(1.0, 10.0, 1.0);
    assert!(matches!(
        estimate_poles(&f, &[&h], None, &PolesConfig::default()),
        Err(PolesError::LengthMismatch { output: 0, .. })
    ));
    let h = vec![Complex64::new(1.0, 0.0); f.len()];
    assert!(matches!(
        estimate_poles(&f, &[&h], None, &PolesConfig::default()),
        Err(PolesError::BandTooSmall { .. })
    ));
}

/// Over 40 noise seeds: worst errors and the fraction of truths within one reported σ, 55–85 %
/// of the 80–120 poles of each case (68 % expected; the binomial spread of the fraction is 4–5 %,
/// so the band is about ±3 of it). Runs in CI (a few seconds in a debug build);
/// `-- --nocapture` prints the figures.
#[test]
fn accuracy_and_sigma_calibration_over_seeds() {
    type Case = (&'static str, System, Vec<f64>, (f64, f64), Vec<usize>);
    let cases: Vec<Case> = vec![
        (
            "3-dof",
            three_dof_chain(),
            grid(5.0, 400.0, 0.125),
            (5.0, 400.0),
            vec![0, 1, 2],
        ),
        (
            "3-dof-sharp",
            three_dof_chain_with(&[0.003, 0.003, 0.003]),
            grid(5.0, 400.0, 0.125),
            (5.0, 400.0),
            vec![0, 1, 2],
        ),
        (
            "2-dof-low",
            zero_g_two_dof(),
            grid(0.05, 5.0, 0.005),
            (0.05, 5.0),
            vec![0, 1],
        ),
    ];
    for (label, sys, f, band, outs) in cases {
        let h = frf(&sys, &f, &outs);
        let (mut worst_f, mut worst_z) = (0.0f64, 0.0f64);
        let (mut in_f, mut in_z, mut total) = (0usize, 0usize, 0usize);
        let seeds = 40;
        for seed in 0..seeds {
            let (noisy, w) = add_noise(&h, 0.01, 1000 + seed);
            let cfg = PolesConfig {
                band_hz: Some(band),
                ..PolesConfig::default()
            };
            let est = estimate_poles(&f, &refs(&noisy), Some(&refs(&w)), &cfg).unwrap();
            check_modes(&est, &sys.modes, label);
            for (p, &(ft, zt)) in est.poles.iter().zip(&sys.modes) {
                worst_f = worst_f.max((p.f_hz - ft).abs() / ft);
                worst_z = worst_z.max((p.zeta - zt).abs() / zt);
                total += 1;
                if (p.f_hz - ft).abs() <= p.f_std.unwrap() {
                    in_f += 1;
                }
                if (p.zeta - zt).abs() <= p.zeta_std.unwrap() {
                    in_z += 1;
                }
            }
        }
        let (cf, cz) = (in_f as f64 / total as f64, in_z as f64 / total as f64);
        println!(
            "{label}: worst |df|/f = {worst_f:.2e}, worst |dzeta|/zeta = {worst_z:.3}, within 1 sigma: f {cf:.2}, zeta {cz:.2} ({total} poles)"
        );
        assert!((0.55..=0.85).contains(&cf) && (0.55..=0.85).contains(&cz));
    }
}

/// Noise of RMS `rel · |H|` of which the share `q` is one relative error common to every output
/// at the line (the input's noise, which divides them all) and the rest independent; the noisy
/// FRFs and the weights `1/σ`.
fn add_input_noise(
    h: &[Vec<Complex64>],
    rel: f64,
    q: f64,
    seed: u64,
) -> (Vec<Vec<Complex64>>, Vec<Vec<f64>>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut normal = || -> Complex64 {
        let (a, b): (f64, f64) = (
            StandardNormal.sample(&mut rng),
            StandardNormal.sample(&mut rng),
        );
        Complex64::new(a, b) / 2f64.sqrt()
    };
    let common: Vec<Complex64> = (0..h[0].len()).map(|_| normal() * rel * q.sqrt()).collect();
    let noisy = h
        .iter()
        .map(|ho| {
            ho.iter()
                .zip(&common)
                .map(|(v, d)| v * (1.0 + d) + normal() * v.norm() * rel * (1.0 - q).sqrt())
                .collect()
        })
        .collect();
    let weights = h
        .iter()
        .map(|ho| ho.iter().map(|v| 1.0 / (rel * v.norm())).collect())
        .collect();
    (noisy, weights)
}

/// Where most of the lines' error is the input's, common to the three outputs (q = 0.8), the
/// refined poles' σ holds the truth as often as it claims only when the estimate is told so
/// ([`LineNoise::input_share`]): over 40 seeds of the three-dof chain, 55–85 % of the 120 poles
/// lie within 1σ in f and in ζ (68 % expected, binomial spread 4 %), while the same data taken
/// as independent outputs give a σ too small (below 55 % in f or ζ: three outputs that share one
/// error count it three times).
#[test]
fn input_noise_common_to_the_outputs_widens_the_pole_sigma() {
    let sys = three_dof_chain();
    let f = grid(5.0, 400.0, 0.125);
    let h = frf(&sys, &f, &[0, 1, 2]);
    let q = vec![vec![0.8; f.len()]; 3];
    let source = vec![vec![0usize; f.len()]; 3];
    let cfg = PolesConfig {
        band_hz: Some((5.0, 400.0)),
        ..PolesConfig::default()
    };
    let mut inside = [[0usize; 2]; 2];
    let mut total = 0;
    for seed in 0..40 {
        let (noisy, w) = add_input_noise(&h, 0.01, 0.8, 2000 + seed);
        let (ws, qs, ss) = (refs(&w), refs(&q), refs(&source));
        let told = LineNoise {
            weights: &ws,
            input_share: &qs,
            source: &ss,
        };
        let seg = [PoleSegment::from((5.0, 400.0))];
        for (case, noise) in [told, LineNoise::independent(&ws)].iter().enumerate() {
            let est = estimate_poles_over(&f, &refs(&noisy), Some(noise), &cfg, &seg).unwrap();
            check_modes(&est, &sys.modes, "3-dof, common input noise");
            for (p, &(ft, zt)) in est.poles.iter().zip(&sys.modes) {
                inside[case][0] += usize::from((p.f_hz - ft).abs() <= p.f_std.unwrap());
                inside[case][1] += usize::from((p.zeta - zt).abs() <= p.zeta_std.unwrap());
            }
        }
        total += sys.modes.len();
    }
    let frac = |n: usize| n as f64 / total as f64;
    println!(
        "within 1 sigma, told the input share: f {:.2}, zeta {:.2}; taken as independent: f {:.2}, zeta {:.2} ({total} poles)",
        frac(inside[0][0]),
        frac(inside[0][1]),
        frac(inside[1][0]),
        frac(inside[1][1])
    );
    assert!((0.55..=0.85).contains(&frac(inside[0][0])), "f, told");
    assert!((0.55..=0.85).contains(&frac(inside[0][1])), "ζ, told");
    assert!(frac(inside[1][0].min(inside[1][1])) < 0.55, "independent");
}

#[test]
fn sharp_peaks_with_few_lines_in_the_half_power_band() {
    // ζ = 0.003 at 15 Hz: half-power bandwidth 2ζf = 0.09 Hz, less than one 0.125 Hz line.
    let sys = three_dof_chain_with(&[0.003, 0.003, 0.003]);
    let f = grid(5.0, 400.0, 0.125);
    let h = frf(&sys, &f, &[0, 1, 2]);
    let (noisy, w) = add_noise(&h, 0.01, 31);
    let est = estimate_poles(&f, &refs(&noisy), Some(&refs(&w)), &PolesConfig::default()).unwrap();
    check_modes(&est, &sys.modes, "3-dof, zeta 0.003");
}

#[test]
fn segmented_estimate_finds_a_low_sharp_mode_on_three_decades() {
    // The three-mass chain with a lightly damped first mode on a 5–2000 Hz grid (0.125 Hz lines):
    // the segments [5, 500] and [20, 2000] each see their own dynamic range, and every mode is
    // kept once, from the segment whose centre is nearest.
    let sys = three_dof_chain_with(&[0.004, 0.016, 0.021]);
    let f = grid(5.0, 2000.0, 0.125);
    let h = frf(&sys, &f, &[0, 1, 2]);
    let (noisy, w) = add_noise(&h, 0.003, 5);
    let est = estimate_poles_segmented(&f, &refs(&noisy), Some(&refs(&w)), &PolesConfig::default())
        .unwrap();
    check_modes(&est, &sys.modes, "3-dof, segmented");
    // Segments over given bands merge the same way, and no pole is reported twice.
    let over = estimate_poles_over(
        &f,
        &refs(&noisy),
        Some(&LineNoise::independent(&refs(&w))),
        &PolesConfig::default(),
        &[(5.0, 400.0).into(), (300.0, 2000.0).into()],
    )
    .unwrap();
    check_modes(&over, &sys.modes, "3-dof, over two bands");
}

/// [`refine::refine_local`] with the default window, both residual terms.
fn refine_local_default(data: &BandData, start: &[Complex64], fixed: &[bool]) -> refine::Refined {
    let cfg = PolesConfig::default();
    refine::refine_local(
        data,
        start,
        fixed,
        cfg.refine_window,
        cfg.refine_min_lines,
        true,
        true,
    )
}

/// A pole-residue FRF at three outputs: mode `r` at `modes[r] = (f, ζ)` with real shape
/// `shapes[r]`, unit modal mass, driven at output 0.
fn pole_residue_frf(modes: &[(f64, f64)], shapes: &[[f64; 3]], f: &[f64]) -> Vec<Vec<Complex64>> {
    (0..3)
        .map(|o| {
            f.iter()
                .map(|&fk| {
                    let s = Complex64::new(0.0, 2.0 * std::f64::consts::PI * fk);
                    modes
                        .iter()
                        .zip(shapes)
                        .map(|(&(fr, z), phi)| {
                            let l = pole_from_f_zeta(fr, z);
                            let r = Complex64::new(0.0, -phi[o] * phi[0] / (2.0 * l.im));
                            r / (s - l) + r.conj() / (s - l.conj())
                        })
                        .sum()
                })
                .collect()
        })
        .collect()
}

/// Eight modes in one band, the hard cases of measured structures together: a close pair
/// (Δf/f = 1 %), a heavily damped mode (ζ = 5 %) beside a lightly damped one (ζ = 0.2 %), and a
/// mode just above the lower band edge (as the F-16's rigid-body modes sit above 2 Hz). Built as
/// a pole-residue sum with real-mode residues that differ between the three outputs (so the
/// pair is separable by its shapes); recovered with no prior frequencies, noise-free and with
/// 1 % noise.
#[test]
fn eight_modes_with_a_close_pair_and_mixed_damping_are_recovered() {
    let modes: [(f64, f64); 8] = [
        (2.1, 0.02),
        (5.0, 0.01),
        (8.0, 0.008),
        (8.08, 0.008),
        (12.0, 0.05),
        (12.9, 0.002),
        (17.0, 0.01),
        (23.0, 0.015),
    ];
    // Mode shapes at three outputs: real, of mixed signs.
    let shapes: [[f64; 3]; 8] = [
        [1.0, 0.8, 0.6],
        [1.0, -0.5, 0.9],
        [0.9, 1.0, -0.4],
        [-0.7, 0.6, 1.0],
        [1.0, 0.4, 0.7],
        [0.3, -1.0, 0.5],
        [1.0, 0.9, -0.8],
        [0.6, -0.7, 1.0],
    ];
    let f = grid(2.0, 25.0, 0.02);
    let h = pole_residue_frf(&modes, &shapes, &f);
    let cfg = PolesConfig {
        band_hz: Some((2.0, 25.0)),
        ..PolesConfig::default()
    };
    let clean = estimate_poles(&f, &refs(&h), None, &cfg).unwrap();
    check_modes(&clean, &modes, "eight modes, noise-free");
    let (noisy, w) = add_noise(&h, 0.01, 8);
    let est = estimate_poles(&f, &refs(&noisy), Some(&refs(&w)), &cfg).unwrap();
    check_modes(&est, &modes, "eight modes, 1 % noise");
}

#[test]
fn mac_is_one_for_proportional_shapes_and_zero_for_orthogonal_ones() {
    let a = [
        Complex64::new(1.0, 0.5),
        Complex64::new(-0.3, 0.2),
        Complex64::new(0.0, 2.0),
    ];
    let factor = Complex64::new(-0.7, 3.0);
    let b: Vec<Complex64> = a.iter().map(|x| x * factor).collect();
    assert!((stabilise::mac(&a, &b) - 1.0).abs() < 1e-14);
    let c = [Complex64::new(1.0, 0.0), Complex64::new(0.0, 0.0)];
    let d = [Complex64::new(0.0, 0.0), Complex64::new(0.0, 5.0)];
    assert_eq!(stabilise::mac(&c, &d), 0.0);
    assert_eq!(stabilise::mac(&c, &[Complex64::new(0.0, 0.0); 2]), 0.0);
    // Between: |1·1 + 1·0|² / (2 · 1).
    let e = [Complex64::new(1.0, 0.0), Complex64::new(1.0, 0.0)];
    assert!((stabilise::mac(&e, &c) - 0.5).abs() < 1e-15);
}

/// The shape LSCF gives each pole, the numerators at its root, is the residue vector over the
/// outputs: on noise-free data the pole of every true mode has the true shape (MAC above
/// 0.999), while the two modes of the close pair, 1 % apart, have shapes far apart (MAC 0.05),
/// which is what lets the shape criterion tell them apart across orders.
#[test]
fn lscf_shapes_are_the_residue_vectors() {
    let modes = [(5.0, 0.01), (8.0, 0.008), (8.08, 0.008), (12.0, 0.02)];
    let shapes = [
        [1.0, -0.5, 0.9],
        [0.9, 1.0, -0.4],
        [-0.7, 0.6, 1.0],
        [0.3, -1.0, 0.5],
    ];
    let f = grid(2.0, 15.0, 0.02);
    let h = pole_residue_frf(&modes, &shapes, &f);
    let cfg = PolesConfig::default();
    let data = band_data(&f, &refs(&h), None, None, LscfWeighting::default()).unwrap();
    let orders = lscf::lscf_orders(&data, &cfg).unwrap();
    let top = orders.last().unwrap();
    let truth = |r: usize| -> Vec<Complex64> {
        (0..3)
            .map(|o| Complex64::new(shapes[r][o] * shapes[r][0], 0.0))
            .collect()
    };
    for (r, &(fr, _)) in modes.iter().enumerate() {
        let (i, _) = top
            .lambdas
            .iter()
            .enumerate()
            .map(|(i, &l)| (i, (pole_f_zeta(l).0 - fr).abs()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        let mac = stabilise::mac(&top.shapes[i], &truth(r));
        assert!(
            mac > 0.999,
            "mode {fr} Hz at order {}: MAC {mac}",
            top.order
        );
    }
    assert!(stabilise::mac(&truth(1), &truth(2)) < 0.1);
}

/// Three modes fitted beside a fourth, strong one that the refinement is not given (a mode the
/// selection missed, or distortion): refined on the lines around each pole, the three come
/// back to the truth; refined over the whole band, the missing mode pulls them.
#[test]
fn local_refinement_is_not_pulled_by_a_mode_it_does_not_model() {
    let modes = [(5.0, 0.01), (12.0, 0.005), (20.0, 0.02)];
    let missing = (8.5, 0.03);
    let shapes = [
        [1.0, -0.5, 0.9],
        [0.3, -1.0, 0.5],
        [0.6, -0.7, 1.0],
        [1.0, 1.0, 1.0],
    ];
    let f = grid(2.0, 25.0, 0.02);
    let all: Vec<(f64, f64)> = modes.iter().copied().chain([missing]).collect();
    let h = pole_residue_frf(&all, &shapes, &f);
    let data = band_data(&f, &refs(&h), None, None, LscfWeighting::default()).unwrap();
    // Start from the truth, off by 0.3 % in f and 20 % in ζ.
    let start: Vec<Complex64> = modes
        .iter()
        .map(|&(fr, z)| pole_from_f_zeta(fr * 1.003, z * 1.2))
        .collect();
    let free = [false; 3];
    let local = refine_local_default(&data, &start, &free);
    let whole = refine::refine(&data, &start, &free, true, true).unwrap();
    let error = |lambdas: &[Complex64]| -> (f64, f64) {
        lambdas
            .iter()
            .zip(&modes)
            .fold((0.0, 0.0), |(ef, ez), (&l, &(fr, z))| {
                let (f, zeta) = pole_f_zeta(l);
                (ef.max((f - fr).abs() / fr), ez.max((zeta - z).abs() / z))
            })
    };
    let (lf, lz) = error(&local.lambdas);
    let (wf, wz) = error(&whole.lambdas);
    assert!(
        lf < 1e-4 && lz < 0.01,
        "local: |df|/f {lf:.1e}, |dζ|/ζ {lz:.3}"
    );
    // (As measured: local 2.6e-5 and 3e-4; whole band 0.55 and 40, a pole taken by the
    // missing mode.)
    assert!(
        wf.max(wz) > 100.0 * lf.max(lz),
        "the whole-band refinement is pulled: |df|/f {wf:.1e}, |dζ|/ζ {wz:.3}"
    );
    assert!(local.std_f_zeta.iter().all(Option::is_some));
}

/// A pole held fixed keeps its value exactly and has no standard deviation, in both
/// refinements. Refined on their own windows, the others come back to the truth beside it
/// (within 1e-4 in f and 1 % in ζ); over the whole band the held pole, 0.2 % off a sharp mode,
/// leaves a misfit that pulls them (5e-4 in f as measured), so only the held pole is checked
/// there.
#[test]
fn a_held_pole_keeps_its_value() {
    let modes = [(5.0, 0.01), (12.0, 0.005), (20.0, 0.02)];
    let shapes = [[1.0, -0.5, 0.9], [0.3, -1.0, 0.5], [0.6, -0.7, 1.0]];
    let f = grid(2.0, 25.0, 0.02);
    let h = pole_residue_frf(&modes, &shapes, &f);
    let data = band_data(&f, &refs(&h), None, None, LscfWeighting::default()).unwrap();
    let start: Vec<Complex64> = modes
        .iter()
        .map(|&(fr, z)| pole_from_f_zeta(fr * 1.002, z * 1.1))
        .collect();
    let held = [false, true, false];
    let whole = refine::refine(&data, &start, &held, true, true).unwrap();
    let local = refine_local_default(&data, &start, &held);
    for r in [&whole, &local] {
        assert_eq!(r.lambdas[1], start[1]);
        assert!(r.std_f_zeta[1].is_none());
        assert!(r.std_f_zeta[0].is_some() && r.std_f_zeta[2].is_some());
    }
    for i in [0, 2] {
        let (fi, zi) = pole_f_zeta(local.lambdas[i]);
        assert!(
            (fi - modes[i].0).abs() / modes[i].0 < 1e-4,
            "{fi} vs {}",
            modes[i].0
        );
        assert!(
            (zi - modes[i].1).abs() / modes[i].1 < 1e-2,
            "{zi} vs {}",
            modes[i].1
        );
    }
}

/// A mode seen by only some channels (its shape is zero elsewhere): found with the others, and
/// its residues are near zero where it is not seen.
#[test]
fn a_mode_on_only_some_channels_is_found() {
    let modes = [(4.0, 0.01), (6.0, 0.01), (9.0, 0.02), (13.0, 0.01)];
    // Mode 2 only on output 0, mode 3 not on output 2 (residues φ_o φ_0).
    let shapes = [
        [1.0, 0.8, 0.6],
        [1.0, 0.0, 0.0],
        [0.5, 1.0, 0.0],
        [1.0, -0.6, 0.9],
    ];
    let f = grid(2.0, 16.0, 0.02);
    let h = pole_residue_frf(&modes, &shapes, &f);
    let (noisy, w) = add_noise(&h, 0.01, 17);
    let cfg = PolesConfig {
        band_hz: Some((2.0, 16.0)),
        ..PolesConfig::default()
    };
    let est = estimate_poles(&f, &refs(&noisy), Some(&refs(&w)), &cfg).unwrap();
    check_modes(&est, &modes, "modes on some channels, 1 % noise");
    for (p, phi) in est.poles.iter().zip(&shapes) {
        let largest = p.residues.iter().map(|r| r.norm()).fold(0.0, f64::max);
        for (o, r) in p.residues.iter().enumerate() {
            if phi[o] == 0.0 {
                assert!(
                    r.norm() < 0.05 * largest,
                    "{} Hz: output {o} has residue {} of {largest}",
                    p.f_hz,
                    r.norm()
                );
            }
        }
    }
}

/// A held pole whose peak lies in a free pole's window is in that window's model (held): next
/// to a neighbour 4 % away, held at its true value, the free pole comes back to the truth;
/// left out of the model, the neighbour's peak would pull it.
#[test]
fn a_held_neighbour_is_modelled_in_the_window() {
    let modes = [(8.0, 0.01), (8.3, 0.01)];
    let shapes = [[1.0, -0.5, 0.9], [0.8, 1.0, -0.6]];
    let f = grid(6.0, 10.0, 0.01);
    let h = pole_residue_frf(&modes, &shapes, &f);
    let data = band_data(&f, &refs(&h), None, None, LscfWeighting::default()).unwrap();
    let start = [
        pole_from_f_zeta(8.0 * 1.002, 0.011),
        pole_from_f_zeta(8.3, 0.01),
    ];
    let r = refine_local_default(&data, &start, &[false, true]);
    assert_eq!(r.lambdas[1], start[1]);
    let (f0, z0) = pole_f_zeta(r.lambdas[0]);
    assert!((f0 - 8.0).abs() / 8.0 < 1e-6, "{f0}");
    assert!((z0 - 0.01).abs() / 0.01 < 1e-4, "{z0}");
}

/// Eighteen lightly damped modes in one band, more than order 40 can hold (two poles per mode
/// and a margin): the order is raised with the peaks of the band, and every mode is found; with
/// the order held at 40 some are missed.
#[test]
fn a_band_dense_with_modes_is_evaluated_to_a_higher_order() {
    let mut rng = ChaCha8Rng::seed_from_u64(18);
    let modes: Vec<(f64, f64)> = (0..18)
        .map(|i| (150.0 * 1.15f64.powi(i), 0.002 + 0.0002 * i as f64))
        .collect();
    let shapes: Vec<[f64; 3]> = (0..modes.len())
        .map(|_| {
            let mut s = [0.0; 3];
            for v in &mut s {
                let x: f64 = StandardNormal.sample(&mut rng);
                *v = 0.4 + x.abs();
            }
            s
        })
        .collect();
    let f = grid(120.0, 2000.0, 0.5);
    let h = pole_residue_frf(&modes, &shapes, &f);
    let (noisy, w) = add_noise(&h, 0.01, 19);
    let cfg = PolesConfig {
        band_hz: Some((120.0, 2000.0)),
        ..PolesConfig::default()
    };
    let est = estimate_poles(&f, &refs(&noisy), Some(&refs(&w)), &cfg).unwrap();
    check_modes(&est, &modes, "eighteen modes");
    let top = est.stabilisation.last().unwrap().order;
    assert!(top > 100, "evaluated to order {top}");
    assert_eq!(
        est.stabilisation.len(),
        20,
        "as many orders as 2..=40 in steps of 2"
    );
    let held = PolesConfig {
        order_per_peak: 0,
        ..cfg
    };
    let at_40 = estimate_poles(&f, &refs(&noisy), Some(&refs(&w)), &held).unwrap();
    assert_eq!(at_40.stabilisation.last().unwrap().order, 40);
    assert!(
        at_40.poles.len() < modes.len(),
        "order 40 finds {} of {} modes",
        at_40.poles.len(),
        modes.len()
    );
}

/// [`LscfWeighting::PerOutput`] leaves σ out of the LSCF stage: the stabilisation diagram is
/// that of unweighted data, however σ varies from line to line; σ still weights the residues.
#[test]
fn per_output_weighting_keeps_sigma_out_of_the_lscf() {
    let sys = three_dof_chain();
    let f = grid(5.0, 400.0, 0.125);
    let h = frf(&sys, &f, &[0, 1, 2]);
    let (noisy, mut w) = add_noise(&h, 0.01, 3);
    // A σ five times larger over a stretch of the band, as a sweep's residual is around a
    // nonlinear mode.
    for wo in &mut w {
        for (k, v) in wo.iter_mut().enumerate() {
            if f[k] > sys.modes[1].0 * 0.8 && f[k] < sys.modes[1].0 * 1.2 {
                *v /= 5.0;
            }
        }
    }
    let cfg = PolesConfig::default();
    let per_output = PolesConfig {
        lscf_weighting: LscfWeighting::PerOutput,
        ..cfg.clone()
    };
    let a = estimate_poles(&f, &refs(&noisy), Some(&refs(&w)), &per_output).unwrap();
    let b = estimate_poles(&f, &refs(&noisy), None, &cfg).unwrap();
    let c = estimate_poles(&f, &refs(&noisy), Some(&refs(&w)), &cfg).unwrap();
    assert_eq!(a.stabilisation, b.stabilisation);
    assert_ne!(
        a.stabilisation, c.stabilisation,
        "σ shapes the signal-to-noise weighting"
    );
    check_modes(&a, &sys.modes, "per-output weighting");
}
