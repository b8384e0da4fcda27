//! Named tolerance assertions and small models shared by the unit tests.

/// Asserts |a − b| ≤ tol·max(|a|, |b|), naming the quantity on failure.
#[track_caller]
pub(crate) fn assert_rel_close(a: f64, b: f64, tol: f64, what: &str) {
    let scale = a.abs().max(b.abs());
    assert!(
        (a - b).abs() <= tol * scale || a == b,
        "{what}: {a} vs {b}, relative error {:e} > {tol:e}",
        (a - b).abs() / scale
    );
}

/// Asserts |a − b| ≤ tol, naming the quantity on failure.
#[track_caller]
pub(crate) fn assert_abs_close(a: f64, b: f64, tol: f64, what: &str) {
    assert!(
        (a - b).abs() <= tol,
        "{what}: {a} vs {b}, difference {:e} > {tol:e}",
        (a - b).abs()
    );
}

/// Asserts that `value` rounds to `printed` at `decimals` decimal places, i.e. that it lies
/// within half a unit of the last printed digit (plus a hair for floating point).
#[track_caller]
pub(crate) fn assert_printed(value: f64, printed: f64, decimals: i32, what: &str) {
    let half = 0.5 * 10f64.powi(-decimals);
    assert!(
        (value - printed).abs() <= half * (1.0 + 1e-9),
        "{what}: computed {value:.6} does not round to the printed {printed} (±{half:e})"
    );
}

/// [GRAIL]'s one-mass pendulum as a chain: a 3.35 kg disk on one 0.7 mm steel wire of 0.151 m,
/// damping ratio 0.01.
pub(crate) fn grail_disk_on_wire() -> crate::chain::ChainDef {
    use crate::chain::{Body, ChainDef, Link};
    ChainDef {
        bodies: vec![Body::with_mass("disk1", 3.35)],
        links: vec![Link::wire(
            "wire1",
            crate::material::Material::steel(),
            0.7e-3,
            0.151,
            1,
            0.01,
        )],
        ..Default::default()
    }
}
