//! One declaration per parameter: what is derived from the core's
//! configuration types instead of written beside them.

use hafc_core::{CompensatorConfig, Scheme};
use hafc_sim::Testbed;
use serde_json::Value;

/// Every number of `v` with its path, depth first.
fn numbers(v: &Value, path: &str, out: &mut Vec<String>) {
    match v {
        Value::Number(_) => out.push(path.to_string()),
        Value::Array(xs) => {
            for (i, x) in xs.iter().enumerate() {
                numbers(x, &format!("{path}/{i}"), out);
            }
        }
        Value::Object(m) => {
            for (k, x) in m {
                numbers(x, &format!("{path}/{k}"), out);
            }
        }
        _ => {}
    }
}

/// The record checksum (`CompensatorConfig::fingerprint`) lists the
/// configuration's values by hand: every one of them is in it, found by
/// walking the configuration's own serialisation, so that a field added to
/// a core configuration type and forgotten there fails here.
#[test]
fn every_value_of_the_configuration_enters_its_fingerprint() {
    let tb = Testbed::default();
    let map = tb.lumped_static_map();
    for scheme in [Scheme::Hybrid, Scheme::Dob] {
        let c = hafc_sim::control::setup::compensator(&tb, scheme, &map).unwrap();
        let v = serde_json::to_value(c).unwrap();
        let mut paths = Vec::new();
        numbers(&v, "", &mut paths);
        assert!(paths.len() > 40, "{} numbers", paths.len());
        for p in &paths {
            let mut changed = v.clone();
            let x = changed.pointer_mut(p).unwrap();
            *x = serde_json::json!(x.as_f64().unwrap() * 1.5 + 0.125);
            let changed: CompensatorConfig<f64> = serde_json::from_value(changed).unwrap();
            assert_ne!(
                changed.fingerprint(),
                c.fingerprint(),
                "{p} is not in the fingerprint"
            );
        }
    }
}

/// The configuration types read as the testbed's sections: a section that
/// is the core's own type takes every key of it and refuses one it does not
/// have, naming it.
#[test]
fn a_section_of_the_cores_type_reads_its_keys_and_refuses_others() {
    let tb = Testbed::from_toml("[observer.load_torque]\ngamma5 = 0.25\n").unwrap();
    assert_eq!(tb.observer.load_torque.gamma5, 0.25);
    assert_eq!(tb.observer.load_torque.gamma, 0.0);
    let err = Testbed::from_toml("[observer.load_torque]\ngain = 0.25\n")
        .unwrap_err()
        .to_string();
    assert!(err.contains("observer.load_torque.gain"), "{err}");
    // refused by the core, named by the key the user wrote
    let err = Testbed::from_toml("[observer.load_torque]\ngamma = -1.0\n")
        .unwrap_err()
        .to_string();
    assert!(err.starts_with("observer.load_torque.gamma: "), "{err}");
    let tb = Testbed::from_toml("[hybrid]\nload_form = \"paper\"\n").unwrap();
    assert_eq!(
        tb.hybrid.load_form,
        hafc_core::load_compensation::LoadForm::Paper
    );
    let err = Testbed::from_toml("[hybrid]\nload_form = \"ahead\"\n")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("load_form") && err.contains("anticipating"),
        "{err}"
    );
}
