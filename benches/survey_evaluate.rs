//! Cost of a campaign evaluation and of the GSI reader (criterion).
//!
//! `cargo bench --bench survey_evaluate` measures, on the synthetic example campaign (four
//! runs, nine set measurements of three sets in two faces with five pointings each):
//! the whole evaluation with per-travel headings (`survey/evaluate_example`), the same
//! with an attitude table (`survey/evaluate_example_attitude`), the seed's 2004 campaign
//! (`survey/evaluate_seed_2004`), and reading GSI-16 text (`survey/read_gsi16`, bytes/s).

use bearing_transfer::survey::gsi::{
    GsiImportOptions, GsiWriteOptions, read_set_measurement, write_set_measurement,
};
use bearing_transfer::survey::{EvaluationParams, evaluate, seed_data};
use criterion::{Criterion, Throughput};
use example::{ExampleGeometry, generate};
use std::hint::black_box;

#[path = "../tests/survey_support/example.rs"]
mod example;

fn main() {
    let mut c = Criterion::default().configure_from_args();
    let example = generate(&ExampleGeometry::default());
    let params = EvaluationParams::default();
    let mut g = c.benchmark_group("survey");
    g.bench_function("evaluate_example", |b| {
        b.iter(|| {
            evaluate(
                black_box(&example.net),
                black_box(&example.protocol),
                Some(&example.travels),
                &params,
            )
            .unwrap()
        })
    });
    g.bench_function("evaluate_example_attitude", |b| {
        b.iter(|| {
            evaluate(
                &example.net,
                &example.protocol,
                Some(&example.attitude),
                &params,
            )
            .unwrap()
        })
    });
    let net = seed_data::august_2004_net();
    let p2004 = seed_data::campaign_2004();
    g.bench_function("evaluate_seed_2004", |b| {
        b.iter(|| evaluate(&net, black_box(&p2004), None, &params).unwrap())
    });
    let text: String = example
        .protocol
        .set_measurements
        .iter()
        .map(|m| write_set_measurement(m, &GsiWriteOptions::default()).unwrap())
        .collect::<Vec<_>>()
        .concat()
        .repeat(20);
    let options = GsiImportOptions::new("H", "EXSK");
    g.throughput(Throughput::Bytes(text.len() as u64));
    g.bench_function("read_gsi16", |b| {
        b.iter(|| read_set_measurement(black_box(&text), &options).unwrap())
    });
    g.finish();
    c.final_summary();
}
