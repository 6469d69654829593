//! The configuration's vocabulary: testbed keys and their errors, events,
//! the signals a run keeps, sweep specifications, and the defaults the
//! Python stub states.

use hafc_sim::Testbed;

/// The Python stub states the supervisor's defaults as the core defines
/// them (the binding takes them from the core).
#[test]
fn the_python_stub_has_the_cores_supervisor_defaults() {
    use hafc_core::supervisor::{DEFAULT_DELTA, DEFAULT_ENTER, DEFAULT_LEAVE};
    let stub = include_str!("../../hafc-py/python/hafc/_hafc.pyi");
    let want = format!(
        "rule: Literal[\"settling\", \"literal\"] = \"settling\", enter: float = {DEFAULT_ENTER}, leave: float = {DEFAULT_LEAVE}, \
         delta: float = {DEFAULT_DELTA}"
    );
    assert!(
        stub.contains(&want),
        "the stub's Supervisor defaults differ from: {want}"
    );
}

/// A controller parameter the core refuses is named by the testbed key the
/// user wrote, not by the core's field: one case per controller section.
#[test]
fn controller_errors_name_the_testbed_key() {
    let cases = [
        (
            "[hybrid]\nenter = 1.5\n",
            "hybrid.enter: out of range: outside (0, 1)",
        ),
        (
            "[hybrid]\nfilter_hz = 0\n",
            "hybrid.filter_hz: must be positive",
        ),
        ("[hybrid]\nleave = -0.1\n", "hybrid.leave: must be positive"),
        (
            "[hybrid]\nrule = \"literal\"\ndelta = 0\n",
            "hybrid.delta: must be positive",
        ),
        (
            "[hybrid]\ngamma_rl = -1\n",
            "hybrid.gamma_rl: must not be negative",
        ),
        (
            "[controller]\nk_p = 0\n",
            "controller.k_p: must be positive",
        ),
        (
            "[controller]\nk_i = -1\n",
            "controller.k_i: must not be negative",
        ),
        ("[observer]\nbeta = 0\n", "observer.beta: must be positive"),
        (
            "[observer]\ngamma = [1e-2, -1.0, 0.0]\n",
            "observer.gamma: must not be negative",
        ),
        (
            "[observer]\ngamma3 = -1\n",
            "observer.gamma3: must not be negative",
        ),
        ("[observer]\nk_s = 0\n", "observer.k_s: must be positive"),
        (
            "[dob]\nbandwidth_hz = 0\n",
            "dob.bandwidth_hz: must be positive",
        ),
        (
            "[estimator]\noffset_walk = -1\n",
            "estimator.offset_walk: must not be negative",
        ),
        (
            "[estimator]\nsliding_speed = -1\n",
            "estimator.sliding_speed: must not be negative",
        ),
        (
            "[timing]\nslow_substeps = 3\n",
            "timing.slow_substeps: must be a divisor of timing.substeps",
        ),
        (
            "[timing]\nsubsteps = 12\nslow_substeps = 8\n",
            "timing.slow_substeps: must be a divisor of timing.substeps",
        ),
        (
            "[timing]\nslaved_rate = 0\n",
            "timing.slaved_rate: must be positive",
        ),
        ("[task]\nvelocity = 0\n", "task.velocity: must be positive"),
        ("[task]\nsnap = -5\n", "task.snap: must be positive"),
        ("[task]\ndwell = -1\n", "task.dwell: must not be negative"),
    ];
    for (text, want) in cases {
        let e = Testbed::from_toml(text).unwrap_err().to_string();
        assert!(e.starts_with(want), "{text:?}: {e}");
    }
}

/// Dotted keys: nesting, flattening, lookup and merging.
mod keys_units {
    use hafc_sim::world::keys::*;
    use toml::Value;

    #[test]
    fn nest_flatten_and_get_agree() {
        let v = nest([
            ("a.b", Value::Integer(1)),
            ("a.c.d", Value::Float(2.5)),
            ("e", Value::Boolean(true)),
        ])
        .unwrap();
        assert_eq!(get(&v, "a.c.d"), Some(&Value::Float(2.5)));
        assert_eq!(get(&v, "a.x"), None);
        let mut flat = Vec::new();
        flatten("", v, &mut flat);
        let keys: Vec<&str> = flat.iter().map(|(k, _)| k.as_str()).collect();
        assert_eq!(keys, ["a.b", "a.c.d", "e"]);
        let err = nest([("a", Value::Integer(1)), ("a.b", Value::Integer(2))]).unwrap_err();
        assert!(err.contains("`a.b`"), "{err}");
    }

    #[test]
    fn merge_refuses_unknown_keys_and_widens_integers() {
        let mut base = nest([("s.x", Value::Float(1.0))]).unwrap();
        merge(&mut base, nest([("s.x", Value::Integer(3))]).unwrap(), "").unwrap();
        assert_eq!(get(&base, "s.x"), Some(&Value::Float(3.0)));
        let err = merge(&mut base, nest([("s.y", Value::Integer(3))]).unwrap(), "").unwrap_err();
        assert_eq!(err, "unknown key `s.y`");
    }
}

/// The flattened sample against the JSON the logs carry.
mod sample_units {
    use hafc_sim::record::sample::*;

    /// `flatten` and `field_names` agree with the JSON the logs carry.
    #[test]
    fn flattening_matches_the_logged_json() {
        let mut s = Sample {
            t: 1.5,
            execution: 3,
            ..Default::default()
        };
        s.plant.z = [1.0, 2.0, 3.0];
        s.compensator.saturated = true;
        s.reference.th_ld[4] = -7.0;
        let names = Sample::field_names();
        let mut values = Vec::new();
        s.flatten(&mut values);
        assert_eq!(names.len(), values.len());
        let json = serde_json::to_value(s).unwrap();
        let mut leaves = 0;
        fn count(v: &serde_json::Value, n: &mut usize) {
            match v {
                serde_json::Value::Object(m) => m.values().for_each(|x| count(x, n)),
                serde_json::Value::Array(a) => a.iter().for_each(|x| count(x, n)),
                _ => *n += 1,
            }
        }
        count(&json, &mut leaves);
        assert_eq!(leaves, names.len());
        for (n, v) in names.iter().zip(&values) {
            let mut x = &json;
            for part in n.split('.') {
                match part.split_once('[') {
                    Some((key, idx)) => {
                        let i: usize = idx.trim_end_matches(']').parse().unwrap();
                        x = &x[key][i];
                    }
                    None => x = &x[part],
                }
            }
            let want = x
                .as_f64()
                .unwrap_or_else(|| if x.as_bool().unwrap() { 1.0 } else { 0.0 });
            assert_eq!(want, *v, "{n}");
        }
        assert_eq!(names[0], "t");
        assert!(names.contains(&"plant.z[2]".to_string()));
    }
}

/// Events: parsing, round trip and errors.
mod scenario_units {
    use hafc_sim::world::scenario::*;

    fn parse(text: &str) -> Result<Vec<Event>, String> {
        let v: toml::Table = toml::from_str(text).unwrap();
        Event::parse_all(v["events"].clone()).map_err(|e| e.to_string())
    }

    #[test]
    fn dotted_and_nested_keys_and_round_trip() {
        let e = parse(
            "[[events]]\nexecution = 3\nfriction.motor.fc = 0.02\n\"drive.j_l\" = 2\n\
             [[events]]\nexecution = 4\nat = 0.5\nfault = \"non_finite\"\nsensor = \"gyro\"\nduration = 0.01\n",
        )
        .unwrap();
        assert_eq!(e[0].execution, 3);
        let mut keys: Vec<&str> = e[0].changes.iter().map(|(k, _)| k.as_str()).collect();
        keys.sort();
        assert_eq!(keys, ["drive.j_l", "friction.motor.fc"]);
        assert_eq!(
            e[1].fault,
            Some(Fault::NonFinite {
                sensor: FaultSensor::Gyro,
                duration: 0.01
            })
        );
        for ev in &e {
            let back = Event::try_from(toml::Table::from(ev.clone())).unwrap();
            let (mut a, mut b) = (back.changes.clone(), ev.changes.clone());
            a.sort_by(|x, y| x.0.cmp(&y.0));
            b.sort_by(|x, y| x.0.cmp(&y.0));
            assert_eq!(
                (back.execution, back.at, back.fault, a),
                (ev.execution, ev.at, ev.fault, b)
            );
        }
    }

    #[test]
    fn bad_events_name_the_event_and_key() {
        let cases = [
            ("fault = \"x\"", "events[0].execution: is required"),
            (
                "execution = -1\nfault = \"x\"",
                "events[0].execution: must be an execution index",
            ),
            (
                "execution = 1\nobserver.k_s = 3",
                "events[0].observer.k_s: not a key an event can change",
            ),
            (
                "execution = 1\ndrive.n = 50",
                "events[0].drive.n: the gear ratio cannot change",
            ),
            (
                "execution = 1\ndrive.u_max = 1",
                "events[0].drive.u_max: a derated torque limit",
            ),
            (
                "execution = 1\nfault = \"melt\"",
                "events[0].fault: unknown fault `melt`",
            ),
            (
                "execution = 1\nfault = \"encoder_stuck\"",
                "events[0].duration: is required",
            ),
            (
                "execution = 1\nfault = \"encoder_spike\"\ncounts = 0",
                "events[0].counts: must not be zero",
            ),
            (
                "execution = 1\nfault = \"non_finite\"\nduration = 1",
                "events[0].sensor: is required",
            ),
            (
                "execution = 1\nfault = \"non_finite\"\nsensor = \"lidar\"\nduration = 1",
                "events[0].sensor: must be one of",
            ),
            (
                "execution = 1\nfault = \"torque_derating\"\nfactor = 1.5",
                "events[0].factor: must lie in (0, 1]",
            ),
            (
                "execution = 1\nfault = \"gyro_dropout\"\nduration = 0.1\nfactor = 0.5",
                "events[0].factor: is not a parameter",
            ),
            (
                "execution = 1\nat = -1\nfault = \"gyro_dropout\"\nduration = 0.1",
                "events[0].at: must not be negative",
            ),
            ("execution = 1", "events[0]: changes nothing"),
        ];
        for (body, want) in cases {
            let err = parse(&format!("[[events]]\n{body}\n")).unwrap_err();
            assert!(err.starts_with(want), "{body}: {err}");
        }
    }
}

/// The choice of signals a run keeps.
mod signals_units {
    use hafc_sim::record::sample::Sample;
    use hafc_sim::record::signals::*;

    #[test]
    fn selection_keeps_the_fields_and_time() {
        let s = Signals::select(&["plant.z", "compensator.u"], 5).unwrap();
        assert_eq!(
            s.names(),
            [
                "t",
                "plant.z[0]",
                "plant.z[1]",
                "plant.z[2]",
                "compensator.u"
            ]
        );
        assert!(s.keeps(0) && s.keeps(10) && !s.keeps(3));
        let mut flat = Vec::new();
        let mut sample = Sample {
            t: 2.0,
            ..Default::default()
        };
        sample.plant.z = [1.0, 2.0, 3.0];
        sample.compensator.u = -0.5;
        sample.flatten(&mut flat);
        assert_eq!(
            s.pick(&flat).collect::<Vec<_>>(),
            [2.0, 1.0, 2.0, 3.0, -0.5]
        );
        let json = s.prune(serde_json::to_value(sample).unwrap());
        assert_eq!(
            json,
            serde_json::json!({"t": 2.0, "plant": {"z": [1.0, 2.0, 3.0]}, "compensator": {"u": -0.5}})
        );
        // a whole group
        let g = Signals::select(&["estimator"], 1).unwrap();
        assert!(g
            .names()
            .iter()
            .skip(1)
            .all(|n| n.starts_with("estimator.")));
    }

    #[test]
    fn bad_selections_name_the_argument() {
        let e = Signals::select(&["plant.thetaL"], 1)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with(
                "signals: unknown signal `plant.thetaL`; known: t, execution, plant.theta_m"
            ),
            "{e}"
        );
        let e = Signals::select(&["plant.z[1]"], 1).unwrap_err().to_string();
        assert_eq!(
            e,
            "signals: `plant.z[1]`: name the field (`plant.z`), not an element of it"
        );
        let e = Signals::select(&["t"], 0).unwrap_err().to_string();
        assert_eq!(e, "every: must be at least 1");
        // a prefix of a name is not a field
        assert!(Signals::select(&["plant.the"], 1).is_err());
        assert!(Signals::none().is_empty() && !Signals::none().keeps(0));
    }
}

/// A sweep's specification: grids, draws and errors.
mod sweep_spec_units {
    use hafc_sim::runs::sweep::SweepSpec;
    use hafc_sim::SimError;
    use std::path::Path;

    fn spec(text: &str) -> Result<SweepSpec, SimError> {
        SweepSpec::from_toml(text, Path::new("."))
    }

    #[test]
    fn grids_multiply_and_draws_repeat() {
        let s = spec(
            r#"
            seeds = [1, 2]
            samples = 3
            [vary]
            "drive.j_l" = [0.004, 0.006]
            "friction.load.sigma2" = { uniform = [0.0, 0.01] }
            "sensors.encoder_counts" = [4096, 8192]
            "#,
        )
        .unwrap();
        assert_eq!(s.keys()[0], "drive.j_l");
        let p = s.plants();
        assert_eq!(p.len(), 2 * 2 * 3);
        assert_eq!(s.tasks().len(), 24);
        // the draws are the same at every grid point, and reproducible
        assert_eq!(p[0][1], p[3][1]);
        assert_ne!(p[0][1], p[1][1]);
        assert_eq!(p, s.plants());
        assert!(p.iter().all(|x| (0.0..0.01).contains(&x[1])));
        let tb = s.testbed_for(&p[4]).unwrap();
        assert_eq!(tb.sensors.encoder_counts, 8192);
        assert_eq!(tb.drive.j_l, 0.004);
        // the canonical TOML round-trips
        assert_eq!(spec(&s.to_toml()).unwrap(), s);
    }

    #[test]
    fn errors_name_the_key() {
        let e = |t: &str| spec(t).unwrap_err().to_string();
        assert_eq!(
            e(r#"vary = { "drive.jl" = [1.0] }"#),
            "vary.\"drive.jl\": unknown testbed key"
        );
        assert_eq!(
            e(r#"vary = { "drive.j_l" = { uniform = [1.0] } }"#),
            "vary.\"drive.j_l\".uniform: expected two numbers"
        );
        assert_eq!(
            e(r#"vary = { "drive.j_l" = { gamma = [1.0, 2.0] } }"#),
            "vary.\"drive.j_l\": unknown distribution `gamma` (uniform, normal or lognormal)"
        );
        assert_eq!(
            e(r#"vary = { "drive.j_l" = { normal = [1.0, 0.5] } }"#),
            "samples: required: vary has distributions to draw from"
        );
        assert!(e(r#"schemes = ["FF-B"]"#).starts_with("schemes: unknown scheme \"FF-B\""));
        assert_eq!(e("executions = 0"), "executions: must be at least 1");
        assert!(e("sample = 3").starts_with("sample: unknown key"));
        let s = spec(r#"vary = { "friction.load.fc" = [-1.0] }"#).unwrap();
        assert_eq!(
            s.validate_plants().unwrap_err().to_string(),
            "plant (friction.load.fc = -1): friction.load.fc: must be positive"
        );
        let s = spec(r#"vary = { "sensors.encoder_counts" = [100.5] }"#).unwrap();
        assert!(s
            .validate_plants()
            .unwrap_err()
            .to_string()
            .contains("not an integer"));
    }
}

/// `timing.slow_substeps` follows a `timing.substeps` set without it, so
/// that a testbed file written for `substeps` alone integrates as it did.
#[test]
fn slow_substeps_follow_substeps() {
    let tb = Testbed::from_toml("[timing]\nsubsteps = 12\n").unwrap();
    assert_eq!(tb.timing.integration().slow_substeps, 12);
    let tb = Testbed::from_toml("[timing]\nsubsteps = 16\nslow_substeps = 4\n").unwrap();
    assert_eq!(tb.timing.integration().slow_substeps, 4);
    // the default is the lagged integration, in the file as in the code
    let lagged = hafc_sim::world::plant::Integration::lagged();
    assert_eq!(Testbed::default().timing.integration(), lagged);
    assert_eq!(Testbed::from_toml("").unwrap().timing.integration(), lagged);
    assert_eq!(Testbed::default().timing.slow_substeps, 4);
    // the settings of an integration give it back
    let steady = hafc_sim::world::plant::Integration::steady();
    let t = Testbed::default().timing.integrating(steady);
    assert_eq!(
        (t.integration(), t.dt),
        (steady, Testbed::default().timing.dt)
    );
}

/// Every number of the testbed, set to a value the core may refuse (zero,
/// negative, huge): where it is refused, the error names a key the user can
/// write (the key itself, or the testbed keys the core's field is built
/// from), never the core's own field alone.
#[test]
fn every_refused_number_is_named_by_a_testbed_key() {
    let tb = Testbed::default();
    let root: toml::Value = toml::from_str(&tb.to_toml()).unwrap();
    let mut all = Vec::new();
    hafc_sim::world::keys::flatten("", root, &mut all);
    let mut unnamed = Vec::new();
    let mut refused = 0;
    for (key, v) in all {
        if key.starts_with("events") || key.starts_with("program") {
            continue;
        }
        let bad: Vec<toml::Value> = match v {
            toml::Value::Float(_) => vec![0.0, -1.0, 1e300]
                .into_iter()
                .map(toml::Value::Float)
                .collect(),
            toml::Value::Integer(_) => vec![0, -1].into_iter().map(toml::Value::Integer).collect(),
            _ => continue,
        };
        for b in bad {
            let user = hafc_sim::world::keys::nest([(key.as_str(), b.clone())]).unwrap();
            if let Err(e) = tb.overridden(user) {
                refused += 1;
                let msg = e.to_string();
                if msg.starts_with("configuration:") {
                    unnamed.push(format!("{key} = {b}: {msg}"));
                }
            }
        }
    }
    println!("{refused} refusals");
    // the case that found the gap: a payload bound named by the user's key
    let e = Testbed::from_toml("[payload]\ngamma = 30.0\nmin_factor = 0\n")
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("payload.min_factor: must be positive"), "{e}");
    assert!(refused > 50, "{refused}");
    assert!(
        unnamed.is_empty(),
        "refused without a testbed key:\n{}",
        unnamed.join("\n")
    );
}
