//! What several test files share: the identification of the testbeds they
//! run, once per test binary.
#![allow(dead_code)]

use hafc_sim::control::map::FrictionMap;
use hafc_sim::runs::identify::MapCache;
use hafc_sim::Testbed;

/// The identifications of the testbeds this binary's tests run.
pub static MAPS: MapCache = MapCache::new();

/// `scheme`'s run of `executions` on `tb` (seed 1), every sample pushed to
/// `log` where one is given.
pub fn run_logged(
    tb: &Testbed,
    scheme: hafc_core::Scheme,
    executions: u32,
    mut log: Option<&mut Vec<hafc_sim::runs::experiment::Sample>>,
) -> hafc_sim::runs::experiment::SchemeRun {
    hafc_sim::runs::experiment::run_scheme(
        tb,
        &map(tb),
        scheme,
        hafc_sim::runs::experiment::RunOptions {
            executions,
            seed: 1,
        },
        &mut |s| {
            if let Some(l) = log.as_deref_mut() {
                l.push(*s);
            }
            Ok(())
        },
        &|| {},
    )
    .unwrap()
}

/// [`run_logged`] without a log.
pub fn run(
    tb: &Testbed,
    scheme: hafc_core::Scheme,
    executions: u32,
) -> hafc_sim::runs::experiment::SchemeRun {
    run_logged(tb, scheme, executions, None)
}

/// The friction map identified on `tb`, once per testbed.
pub fn map(tb: &Testbed) -> FrictionMap {
    MAPS.get(tb).expect("the testbed identifies")
}

/// The family of plants (`family.toml`): the default and plants nobody
/// tuned for.
pub fn family() -> Vec<(String, Testbed)> {
    let tb = Testbed::default();
    let base = toml::Value::try_from(&tb).unwrap();
    let file: toml::Value = toml::from_str(include_str!("../../family.toml")).unwrap();
    let plants = file["plant"].as_array().expect("[[plant]] tables");
    plants
        .iter()
        .map(|p| {
            let mut pairs = Vec::new();
            let table = |k: &str| {
                p.get(k)
                    .and_then(|t| t.as_table())
                    .cloned()
                    .unwrap_or_default()
            };
            for (k, f) in table("scale") {
                let x = hafc_sim::world::keys::get(&base, &k)
                    .and_then(|v| v.as_float())
                    .expect("a number");
                pairs.push((k, toml::Value::Float(x * f.as_float().expect("a factor"))));
            }
            pairs.extend(table("set"));
            let user =
                hafc_sim::world::keys::nest(pairs.iter().map(|(k, v)| (k.as_str(), v.clone())))
                    .unwrap();
            let name = p["name"].as_str().expect("a name").to_string();
            (name, tb.overridden(user).unwrap())
        })
        .collect()
}
