//! LLCEM generation throughput (encounters per second), sequential and on all rayon threads.

use std::hint::black_box;
use std::path::PathBuf;

use casx_encounters::{
    BayesNetModel, EncounterGenerator, LlcemGenerator, LlcemModel, NoObserver, SampleStats,
    generate_range,
};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};

fn model_path() -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/encounter-models/mitll-em-model-manned-bayes/cor_v1.txt");
    p.is_file().then_some(p)
}

fn bench(c: &mut Criterion) {
    let Some(path) = model_path() else {
        eprintln!("skipping: cor_v1.txt is not in ../shared");
        return;
    };
    let model = LlcemModel::new(BayesNetModel::from_file(&path).expect("cor_v1.txt parses"))
        .expect("LLCEM");
    let generator = LlcemGenerator::new(model);
    let mut group = c.benchmark_group("llcem");
    group.throughput(Throughput::Elements(1));
    group.bench_function("one encounter", |b| {
        let mut i = 0u64;
        b.iter(|| {
            i += 1;
            let mut stats = SampleStats::default();
            black_box(generator.generate(7, i, &mut stats))
        })
    });
    let batch = 20_000u64;
    group.throughput(Throughput::Elements(batch));
    group.sample_size(10);
    group.bench_function("20000 encounters, all threads", |b| {
        b.iter(|| {
            let mut n = 0u64;
            generate_range(&generator, 7, 0, batch, &NoObserver, |e| {
                black_box(e);
                n += 1;
                Ok(())
            })
            .expect("generation");
            n
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
