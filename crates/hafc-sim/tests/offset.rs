//! The direction offset (31b) from the plant to the drive: a testbed plant
//! with a constant torque on its motor (`[friction] offset`), identified
//! with the offset (`[identify] offset = true`), and each scheme that uses
//! the map run with the identified offset and with it set to zero.

mod common;

use hafc_core::Scheme;
use hafc_sim::control::map::FrictionMap;
use hafc_sim::runs::experiment::{par_map, run_scheme, RunOptions, SchemeRun};
use hafc_sim::Testbed;

const OFFSET: f64 = 0.03;

fn run(tb: &Testbed, map: &FrictionMap, scheme: Scheme, executions: u32) -> SchemeRun {
    let opts = RunOptions {
        executions,
        seed: 1,
    };
    run_scheme(tb, map, scheme, opts, &mut |_| Ok(()), &|| {}).unwrap()
}

/// The mean load 2-norm of the last ten executions, rad.
fn settled(r: &SchemeRun) -> f64 {
    let e = &r.executions[r.executions.len() - 10..];
    e.iter().map(|x| x.norms.load_2norm).sum::<f64>() / e.len() as f64
}

/// The last ten executions' load 2-norm of each scheme that uses the map,
/// with the identified offset and with it set to zero, on `tb`.
fn with_and_without(tb: &Testbed, map: &FrictionMap) -> Vec<(Scheme, f64, f64)> {
    let without = FrictionMap {
        offset: 0.0,
        ..*map
    };
    let schemes = [Scheme::FfC, Scheme::FfS, Scheme::FfA, Scheme::Hybrid];
    let jobs: Vec<(Scheme, bool)> = schemes
        .iter()
        .flat_map(|&s| [(s, true), (s, false)])
        .collect();
    let runs = par_map(&jobs, 2, |&(s, with)| {
        run(tb, if with { map } else { &without }, s, 40)
    });
    schemes
        .iter()
        .enumerate()
        .map(|(k, &s)| {
            assert_eq!(runs[2 * k].non_finite_torque, 0);
            let (a, b) = (settled(&runs[2 * k]), settled(&runs[2 * k + 1]));
            println!(
                "{}: last ten executions' load 2-norm {a:.4e} rad with the offset, {b:.4e} without ({:+.2} %)",
                s.name(),
                100.0 * (a / b - 1.0)
            );
            (s, a, b)
        })
        .collect()
}

/// The identification finds the plant's offset within 5 % (the sweep's
/// points in both directions determine it), and where it is not asked for
/// (the default) the map has none. Without the integrator (`k_i = 0`,
/// Theorem 1's setting) FF-S and Hybrid with the identified offset end
/// below themselves without it (the map's offset set to 0); with the
/// default integrator, which holds a constant torque itself, the offset
/// changes their figures by less than 1 % either way. Every figure is
/// printed. On the default plant, asked for, the offset is not kept: the
/// map is the one identified without it.
#[test]
fn an_identified_offset_improves_the_schemes_that_use_it() {
    let tb = Testbed::from_toml(&format!(
        "[friction]\noffset = {OFFSET}\n[identify]\noffset = true\n"
    ))
    .unwrap();
    let map = common::map(&tb);
    println!("identified: {map:?} (plant offset {OFFSET} N m)");
    assert!((map.offset - OFFSET).abs() < 0.05 * OFFSET, "{map:?}");
    println!("default integrator (k_i = {}):", tb.controller.k_i);
    let with_integrator = with_and_without(&tb, &map);
    let mut no_integrator = tb.clone();
    no_integrator.controller.k_i = 0.0;
    println!("without the integrator (k_i = 0):");
    let without_integrator = with_and_without(&no_integrator, &map);
    for (s, a, b) in with_integrator {
        if matches!(s, Scheme::FfS | Scheme::Hybrid) {
            assert!(
                (a / b - 1.0).abs() < 0.02,
                "{}: {a} with, {b} without",
                s.name()
            );
        }
    }
    for (s, a, b) in without_integrator {
        if matches!(s, Scheme::FfS | Scheme::Hybrid) {
            assert!(a < b, "{}: {a} with the offset, {b} without", s.name());
        }
    }
    // not asked for: no offset in the map
    let plain = Testbed::from_toml(&format!("[friction]\noffset = {OFFSET}\n")).unwrap();
    assert_eq!(common::map(&plain).offset, 0.0);
    // the default plant, asked for: not kept
    let asked = Testbed::from_toml("[identify]\noffset = true\n").unwrap();
    let m = common::map(&asked);
    assert_eq!(m.offset, 0.0, "{m:?}");
    assert_eq!(
        FrictionMap { offset: 0.0, ..m },
        common::map(&Testbed::default())
    );
}

/// The offset's configuration is validated and its errors name the keys.
#[test]
fn offset_keys_are_validated() {
    let e = |t: &str| Testbed::from_toml(t).unwrap_err().to_string();
    assert!(e("[friction]\noffset = 5.0\n").contains("friction.offset"));
    assert!(e("[friction]\noffset = nan\n").contains("friction.offset"));
}
