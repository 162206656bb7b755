//! Every numeric configuration field, perturbed to the values that break controllers
//! (0, ±subnormal, tiny, huge, ±∞, NaN, sign flips, ×10, ÷10): `Controller::new` either
//! rejects it naming that field (or a relation naming it), or the controller walks 20 s
//! with finite telemetry and targets within the (perturbed) joint limits.
//!
//! The fields are found by serialising `Config::default()` (serde), so a field added
//! later is covered without touching this test.

use capture_step::synthetic::{SyntheticRobot, TiltBump};
use capture_step_core::{Command, Config, ConfigErrorReason, Controller, JointId, Mode};

const DT: f32 = 0.01;

/// Every numeric leaf of a TOML tree, with its dotted path (array items as `[i]`).
fn numeric_leaves(value: &toml::Value, path: &str, out: &mut Vec<String>) {
    match value {
        toml::Value::Table(t) => {
            for (k, v) in t {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                numeric_leaves(v, &p, out);
            }
        }
        toml::Value::Array(a) => {
            for (i, v) in a.iter().enumerate() {
                numeric_leaves(v, &format!("{path}[{i}]"), out);
            }
        }
        toml::Value::Float(_) | toml::Value::Integer(_) => out.push(path.to_string()),
        _ => {}
    }
}

fn leaf_mut<'a>(root: &'a mut toml::Value, path: &str) -> &'a mut toml::Value {
    let mut v = root;
    for part in path.split('.') {
        let (key, index) = match part.find('[') {
            Some(i) => (
                &part[..i],
                Some(part[i + 1..part.len() - 1].parse::<usize>().unwrap()),
            ),
            None => (part, None),
        };
        v = v.get_mut(key).unwrap();
        if let Some(i) = index {
            v = v.get_mut(i).unwrap();
        }
    }
    v
}

/// The parameter name the controller uses for a TOML path: joint arrays are indexed
/// by joint name.
fn parameter_name(path: &str) -> String {
    match path.find('[') {
        Some(i) => {
            let index: usize = path[i + 1..path.len() - 1].parse().unwrap();
            format!("{}.{:?}", &path[..i], JointId::ALL[index])
        }
        None => path.to_string(),
    }
}

fn float_perturbations(v: f64) -> Vec<f64> {
    let mut out = vec![
        0.0,
        1e-40,
        -1e-40,
        1e-30,
        -1e-30,
        1e-6,
        1e30,
        -1e30,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NAN,
        -v,
        10.0 * v,
        v / 10.0,
        v + 1.0,
    ];
    out.retain(|x| x.to_bits() != v.to_bits());
    out
}

/// Walks 20 s (start, a command, a tilt bump) and checks every tick.
fn walks_safely(config: &Config, label: &str) {
    let mut controller = Controller::new(config).unwrap();
    let mut robot = SyntheticRobot::new(DT, 5);
    robot.bump = Some(TiltBump {
        start: 8.0,
        duration: 0.1,
        roll: 0.2,
        pitch: -0.1,
    });
    controller.set_walking(true);
    controller.set_command(Command::new(0.4, -0.2, 0.2));
    let limits = config.motion.joint_limits;
    for tick in 0..(20.0 / DT) as usize {
        let targets = controller.tick(&robot.sensors());
        for j in JointId::ALL {
            let q = targets[j];
            assert!(
                q.is_finite() && q >= limits.min[j] && q <= limits.max[j],
                "{label}: tick {tick}: {j:?} = {q} outside [{}, {}]",
                limits.min[j],
                limits.max[j]
            );
        }
        let telemetry = serde_json::to_value(controller.telemetry()).unwrap();
        assert_all_finite(&telemetry, label, tick);
        robot.actuate(&targets);
    }
    // A config that validates must also be able to walk, not freeze in Starting.
    assert!(
        matches!(controller.mode(), Mode::Walking | Mode::Fallen),
        "{label}: mode {:?} after 20 s",
        controller.mode()
    );
}

fn assert_all_finite(v: &serde_json::Value, label: &str, tick: usize) {
    match v {
        // serde_json writes a non-finite float as null.
        serde_json::Value::Null => panic!("{label}: tick {tick}: non-finite telemetry"),
        serde_json::Value::Number(n) => {
            assert!(
                n.as_f64().is_some_and(f64::is_finite),
                "{label}: tick {tick}: {n}"
            )
        }
        serde_json::Value::Array(a) => a.iter().for_each(|x| assert_all_finite(x, label, tick)),
        serde_json::Value::Object(o) => o.values().for_each(|x| assert_all_finite(x, label, tick)),
        _ => {}
    }
}

/// True if an explanation names the parameter: in full, or (for the two ends of an
/// interval, `….min`/`….max`) the interval.
fn mentions(why: &str, name: &str) -> bool {
    why.contains(name)
        || name
            .strip_suffix(".min")
            .or_else(|| name.strip_suffix(".max"))
            .is_some_and(|interval| why.contains(interval))
}

#[test]
fn every_numeric_field_is_bounded_or_harmless() {
    let default = toml::Value::try_from(Config::default()).unwrap();
    let mut leaves = Vec::new();
    numeric_leaves(&default, "", &mut leaves);
    // The walk over the tree is the coverage: make sure it saw the whole config.
    assert!(
        leaves.len() >= 100,
        "only {} numeric fields found",
        leaves.len()
    );
    let (mut rejected, mut accepted) = (0, 0);
    for path in &leaves {
        let name = parameter_name(path);
        let original = leaf_mut(&mut default.clone(), path).clone();
        let candidates: Vec<toml::Value> = match original {
            toml::Value::Float(v) => float_perturbations(v)
                .into_iter()
                .map(toml::Value::Float)
                .collect(),
            toml::Value::Integer(v) => [0, 1, 2, v * 10, i64::from(u32::MAX)]
                .into_iter()
                .filter(|&x| x != v)
                .map(toml::Value::Integer)
                .collect(),
            _ => unreachable!(),
        };
        for candidate in candidates {
            let mut tree = default.clone();
            *leaf_mut(&mut tree, path) = candidate.clone();
            // A value the field's type cannot hold (an integer beyond usize) is refused
            // by deserialisation already; everything else reaches the controller.
            let Ok(config) = tree.try_into::<Config>() else {
                continue;
            };
            let label = format!("{name} = {candidate}");
            match Controller::new(&config) {
                Err(e) => {
                    rejected += 1;
                    let names_it = e.parameter == name
                        || matches!(e.reason, ConfigErrorReason::MustExceed { other } | ConfigErrorReason::MustNotExceed { other } if other == name)
                        || matches!(e.reason, ConfigErrorReason::Invalid(why) if mentions(why, &name));
                    assert!(
                        names_it,
                        "{label}: rejected as `{e}`, which does not name it"
                    );
                }
                Ok(_) => {
                    accepted += 1;
                    walks_safely(&config, &label);
                }
            }
        }
    }
    eprintln!(
        "{} fields: {rejected} perturbations rejected, {accepted} accepted and walked 20 s",
        leaves.len()
    );
    assert!(rejected > 0 && accepted > 0);
}
