//! Writes `report.html`, `frf.uff`, `compare.html` and `compare.json` of a synthetic three-mass
//! experiment (two 3.35 kg disks and a 15.88 kg cylinder on 0.7 mm steel wires, wires 30 % softer
//! than designed) into the directory given as the first argument.
//!
//! ```text
//! cargo run -p reports --example sample_report -- OUT_DIR
//! tests/browser/screenshot.sh OUT_DIR/report.html report.png
//! ```
#[path = "../src/sample.rs"]
mod sample;

// `sample` names the crate's types through `crate::*`, as it does inside the crate.
use reports::*;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args_os()
        .nth(1)
        .ok_or("usage: sample_report OUT_DIR")?;
    let s = sample::three_mass();
    let meta = UffMeta {
        experiment: "three-mass".into(),
        input_channel: "base".into(),
        date: "12-DEC-26 09:00:00".into(),
        ..Default::default()
    };
    let mut other = s.data.summary.clone();
    other.experiment = "three-mass-clamped".into();
    for l in &mut other.links {
        l.correction = l.correction.map(|c| (c + 0.29).min(1.02));
    }
    other.links.push(reports::LinkResult {
        name: "bellows".into(),
        correction: Some(1.1),
        correction_std: Some(0.05),
        ..Default::default()
    });
    other.warnings.clear();
    let compare = CompareData {
        experiments: vec![
            NamedSummary {
                name: "three-mass".into(),
                summary: s.data.summary.clone(),
            },
            NamedSummary {
                name: "three-mass-clamped".into(),
                summary: other,
            },
        ],
    };
    let comparison = Comparison::new(&compare);
    OutputDir::new(&out).write(&[
        &HtmlReport::new(&s.data),
        &UffFrf::new(&s.table, &meta),
        &CompareHtml::new(&comparison, "ident 0.1.0"),
        &CompareJson::new(&comparison),
    ])?;
    Ok(())
}
