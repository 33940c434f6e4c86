//! Nothing panics on user input: arbitrary protocol JSON (random text, and valid
//! protocols with random parts replaced by random JSON), arbitrary GSI text and arbitrary
//! attitude tables either parse and evaluate or give an error.

#[path = "survey_support/example.rs"]
mod example;

use bearing_transfer::survey::gsi::{GsiImportOptions, read_set_measurement};
use bearing_transfer::survey::{
    EvaluationParams, HeadingInput, Net, Protocol, evaluate, parse_attitude_table, seed_data,
};
use example::{ExampleGeometry, generate};
use proptest::prelude::*;
use serde_json::Value;
use std::sync::OnceLock;

struct Fixtures {
    example_net: Net,
    example_protocol: Value,
    example_travels: HeadingInput,
    seed_net: Net,
    seed_2004: Value,
    seed_2005: Value,
}

fn fixtures() -> &'static Fixtures {
    static F: OnceLock<Fixtures> = OnceLock::new();
    F.get_or_init(|| {
        let mut g = ExampleGeometry::default();
        g.runs.truncate(2);
        g.sets = 2;
        let c = generate(&g);
        Fixtures {
            example_net: c.net,
            example_protocol: serde_json::to_value(&c.protocol).unwrap(),
            example_travels: c.travels,
            seed_net: seed_data::august_2004_net(),
            seed_2004: serde_json::from_str(seed_data::CAMPAIGN_2004_JSON).unwrap(),
            seed_2005: serde_json::from_str(seed_data::CAMPAIGN_2005_JSON).unwrap(),
        }
    })
}

fn json_value() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::Bool),
        any::<i64>().prop_map(Value::from),
        any::<u32>().prop_map(Value::from),
        prop_oneof![
            any::<f64>(),
            -1e3f64..1e3,
            Just(0.0),
            Just(200.0),
            Just(400.0),
            Just(1e308)
        ]
        .prop_filter_map("finite", |f| serde_json::Number::from_f64(f)
            .map(Value::Number)),
        "[a-zA-Z0-9_ ]{0,8}".prop_map(Value::String),
        prop_oneof![
            Just("far_target"),
            Just("anchor_mirror"),
            Just("plate_mirror"),
            Just("gap1"),
            Just("I"),
            Just("II"),
            Just("sets"),
            Just("delta_psi"),
            Just("alphas"),
            Just("H1"),
            Just("F1")
        ]
        .prop_map(|s| Value::String(s.into())),
    ];
    leaf.prop_recursive(3, 16, 4, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..4).prop_map(Value::Array),
            prop::collection::vec(("[a-z_]{1,12}", inner), 0..4)
                .prop_map(|kv| Value::Object(kv.into_iter().collect())),
        ]
    })
}

/// JSON pointers of every node of a value.
fn pointers(v: &Value, here: String, out: &mut Vec<String>) {
    match v {
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                pointers(x, format!("{here}/{i}"), out);
            }
        }
        Value::Object(o) => {
            for (k, x) in o {
                pointers(
                    x,
                    format!("{here}/{}", k.replace('~', "~0").replace('/', "~1")),
                    out,
                );
            }
        }
        _ => {}
    }
    out.push(here);
}

/// GSI-like text: measurement lines (words 11, 21, 22 and some others) with mostly
/// valid unit codes and values, in GSI-8 or GSI-16, sometimes with a character changed.
fn gsi_text() -> impl Strategy<Value = String> {
    let line = (
        any::<bool>(),
        prop_oneof![
            Just("1"), Just("2"), Just("AM"), Just("PM"), Just("GAP1"), Just("GAP1U"),
            Just("EXFZ1O"), Just("EXFZ2O")
        ],
        prop_oneof![40 => Just('2'), 4 => Just('3'), 4 => Just('4'), 1 => Just('5'), 1 => Just('.')],
        prop_oneof![30 => 0u64..36_000_000, 1 => 0u64..100_000_000],
        prop_oneof![
            15 => 9_000_000u64..11_000_000,
            15 => 29_000_000u64..31_000_000,
            1 => 0u64..100_000_000
        ],
        prop::collection::vec((prop_oneof![Just("31"), Just("51"), Just("87"), Just("88"), Just("41")], 0u64..99_999_999), 0..3),
        prop::option::weighted(0.05, (any::<prop::sample::Index>(), any::<char>())),
    )
        .prop_map(|(sixteen, id, unit, hz, z, extra, corrupt)| {
            let (star, len) = if sixteen { ("*", 16) } else { ("", 8) };
            let mut l = format!("{star}110001+{id:0>len$} 21.10{unit}+{hz:0len$} 22.10{unit}+{z:0len$}");
            for (wi, v) in extra {
                if wi == "51" {
                    let w = len - 4;
                    let ppm = v % 10u64.pow(w as u32);
                    l.push_str(&format!(" 51....+{ppm:0w$}-{:03}", v % 1000));
                } else {
                    l.push_str(&format!(" {wi}...0+{v:0len$}"));
                }
            }
            if let Some((at, c)) = corrupt {
                let mut chars: Vec<char> = l.chars().collect();
                let i = at.index(chars.len());
                chars[i] = c;
                l = chars.into_iter().collect();
            }
            l
        });
    prop::collection::vec(line, 0..10).prop_map(|lines| lines.join("\n"))
}

/// A change to one node of a JSON document, chosen by the node's type so that most
/// mutated documents still deserialise; sometimes a wild replacement of any type.
#[derive(Clone, Debug)]
struct Mutation {
    number: f64,
    text: String,
    /// 0: replace the node, 1: remove it from its array or object, 2: duplicate it in its
    /// array.
    structural: u8,
    wild: Option<Value>,
}

fn mutation() -> impl Strategy<Value = Mutation> {
    (
        prop_oneof![
            any::<f64>(),
            -500.0f64..500.0,
            Just(400.0),
            Just(200.0),
            Just(0.0),
            Just(-1.0),
            0.0f64..3.0
        ],
        prop_oneof![
            Just("H1"),
            Just("F1"),
            Just("H2"),
            Just("EXSK"),
            Just("EXSF"),
            Just("EXFZ1O"),
            Just("3650036"),
            Just("I"),
            Just("II"),
            Just("anchor_mirror"),
            Just("plate_mirror"),
            Just("gap1"),
            Just("gap1_levelled"),
            Just(""),
            Just("x")
        ],
        prop_oneof![6 => Just(0u8), 2 => Just(1u8), 1 => Just(2u8)],
        prop_oneof![9 => Just(None), 1 => json_value().prop_map(Some)],
    )
        .prop_map(|(number, text, structural, wild)| Mutation {
            number,
            text: text.into(),
            structural,
            wild,
        })
}

fn apply(mut v: Value, mutations: &[(usize, Mutation)]) -> Value {
    for (index, m) in mutations {
        let mut ps = Vec::new();
        pointers(&v, String::new(), &mut ps);
        let p = ps[index % ps.len()].clone();
        if p.is_empty() {
            continue;
        }
        let (parent, key) = p.rsplit_once('/').unwrap_or(("", ""));
        if m.structural != 0 && m.wild.is_none() {
            match v.pointer_mut(parent) {
                Some(Value::Array(a)) => {
                    if let Ok(i) = key.parse::<usize>()
                        && i < a.len()
                    {
                        if m.structural == 1 {
                            a.remove(i);
                        } else {
                            let x = a[i].clone();
                            a.push(x);
                        }
                    }
                }
                Some(Value::Object(o)) if m.structural == 1 => {
                    o.remove(&key.replace("~1", "/").replace("~0", "~"));
                }
                _ => {}
            }
            continue;
        }
        let Some(node) = v.pointer_mut(&p) else {
            continue;
        };
        let replacement = match (&m.wild, &*node) {
            (Some(w), _) => w.clone(),
            (None, Value::Number(n)) if n.is_u64() => Value::from(m.number.abs().min(1e6) as u64),
            (None, Value::Number(_)) => {
                serde_json::Number::from_f64(m.number).map_or(Value::Null, Value::Number)
            }
            (None, Value::String(_)) => Value::String(m.text.clone()),
            (None, Value::Bool(b)) => Value::Bool(!b),
            (None, _) => continue,
        };
        *node = replacement;
    }
    v
}

fn evaluate_quietly(net: &Net, protocol: &Protocol, headings: Option<&HeadingInput>) {
    let _ = evaluate(net, protocol, headings, &EvaluationParams::default());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 192, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_text_as_protocol_does_not_panic(text in "\\PC{0,200}") {
        let f = fixtures();
        if let Ok(p) = serde_json::from_str::<Protocol>(&text) {
            evaluate_quietly(&f.seed_net, &p, None);
        }
        let _ = serde_json::from_str::<HeadingInput>(&text);
        let _ = serde_json::from_str::<EvaluationParams>(&text);
        let _ = parse_attitude_table(&text);
    }

    #[test]
    fn mutated_protocols_do_not_panic(
        which in 0usize..3,
        mutations in prop::collection::vec((any::<usize>(), mutation()), 1..4),
    ) {
        let f = fixtures();
        let (base, net, headings) = match which {
            0 => (&f.example_protocol, &f.example_net, Some(&f.example_travels)),
            1 => (&f.seed_2004, &f.seed_net, None),
            _ => (&f.seed_2005, &f.seed_net, None),
        };
        let v = apply(base.clone(), &mutations);
        if let Ok(p) = serde_json::from_value::<Protocol>(v) {
            evaluate_quietly(net, &p, headings);
        }
    }

    #[test]
    fn mutated_heading_inputs_and_params_do_not_panic(
        mutations in prop::collection::vec((any::<usize>(), mutation()), 1..3),
        params in prop::collection::vec((any::<usize>(), mutation()), 0..3),
    ) {
        let f = fixtures();
        let h = apply(serde_json::to_value(&f.example_travels).unwrap(), &mutations);
        let p = apply(serde_json::to_value(EvaluationParams::default()).unwrap(), &params);
        if let (Ok(h), Ok(params)) = (
            serde_json::from_value::<HeadingInput>(h),
            serde_json::from_value::<EvaluationParams>(p),
        ) {
            let protocol: Protocol = serde_json::from_value(f.example_protocol.clone()).unwrap();
            let _ = evaluate(&f.example_net, &protocol, Some(&h), &params);
        }
    }

    #[test]
    fn arbitrary_gsi_text_does_not_panic(
        text in gsi_text(),
        noise in "\\PC{0,80}",
    ) {
        let f = fixtures();
        for t in [text.as_str(), noise.as_str(), &format!("{text}{noise}")] {
            let options = GsiImportOptions::new("G", "EXSK");
            if let Ok(import) = read_set_measurement(t, &options) {
                let mut p: Protocol = serde_json::from_value(f.example_protocol.clone()).unwrap();
                p.set_measurements[0] = import.measurement;
                evaluate_quietly(&f.example_net, &p, Some(&f.example_travels));
            }
        }
    }
}

#[test]
fn the_mutation_harness_reaches_deep_fields() {
    let f = fixtures();
    let mut ps = Vec::new();
    pointers(&f.example_protocol, String::new(), &mut ps);
    assert!(ps.iter().any(|p| p.ends_with("/hz_gon")), "{}", ps.len());
}
