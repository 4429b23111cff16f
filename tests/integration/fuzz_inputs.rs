//! Property test over generated data files: every registered system's TOML, mutated at random
//! (values swapped for hostile numbers or strings, lines dropped or duplicated, text cut off),
//! goes through parsing and every pre-simulation check. Each case ends in a clear error or a
//! prepared run; none panics. 10,000 cases.

use proptest::prelude::*;
use xval::data::config::SystemConfig;

const HOSTILE: &[&str] = &[
    "0",
    "-0.0",
    "-1",
    "1e300",
    "-1e300",
    "1e-300",
    "nan",
    "inf",
    "-inf",
    "\"x\"",
    "[]",
    "{}",
    "true",
    "99999999999999999999",
    "1e8",
    "3",
    "0.001",
    "[1.0, 0.5]",
    "[0.5, 1.0, 2.0]",
    "[]",
    "{ kind = \"sine\" }",
    "{ kind = \"constant\", value = 1e308 }",
];

#[derive(Debug, Clone)]
enum Mutation {
    /// Replace the value of line `line` (text after `=`) by a hostile one.
    Value {
        line: usize,
        with: usize,
    },
    Drop {
        line: usize,
    },
    Duplicate {
        line: usize,
    },
    Truncate {
        at: usize,
    },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        4 => (any::<usize>(), 0..HOSTILE.len()).prop_map(|(line, with)| Mutation::Value { line, with }),
        1 => any::<usize>().prop_map(|line| Mutation::Drop { line }),
        1 => any::<usize>().prop_map(|line| Mutation::Duplicate { line }),
        1 => any::<usize>().prop_map(|at| Mutation::Truncate { at }),
    ]
}

fn apply(text: &str, muts: &[Mutation]) -> String {
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    for m in muts {
        if lines.is_empty() {
            break;
        }
        let n = lines.len();
        match m {
            Mutation::Value { line, with } => {
                let l = &mut lines[line % n];
                if let Some(eq) = l.find('=') {
                    *l = format!("{}= {}", &l[..eq], HOSTILE[*with]);
                }
            }
            Mutation::Drop { line } => {
                lines.remove(line % n);
            }
            Mutation::Duplicate { line } => {
                let l = lines[line % n].clone();
                lines.insert(line % n, l);
            }
            Mutation::Truncate { at } => {
                let joined = lines.join("\n");
                let mut cut = at % (joined.len() + 1);
                while !joined.is_char_boundary(cut) {
                    cut -= 1;
                }
                lines = joined[..cut].lines().map(String::from).collect();
            }
        }
    }
    lines.join("\n")
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 10_000, failure_persistence: None, ..ProptestConfig::default() })]
    #[test]
    fn mutated_data_files_never_panic(which in any::<usize>(), muts in proptest::collection::vec(mutation(), 1..4)) {
        let systems = xval_systems::all();
        let sys = systems[which % systems.len()];
        let text = std::fs::read_to_string(xval_systems::data_dir().join(format!("{}.toml", sys.id()))).unwrap();
        let mutated = apply(&text, &muts);
        if let Ok(cfg) = SystemConfig::parse(&mutated) {
            for run in cfg.runs.keys() {
                if let Err(e) = xval::pipeline::prepare(sys, &cfg, run) {
                    prop_assert!(!e.trim().is_empty());
                }
            }
        }
    }
}
