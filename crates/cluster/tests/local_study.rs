//! The study's job graph run by the local backend, its runs in two shards each (array tasks,
//! then merges), gives the results of the study run whole (`casx_study::run`), byte for byte.
//! Needs the MIT LL models in `../shared` (skipped with the reason printed otherwise).

use std::time::SystemTime;

use casx_cluster::study::{LocalStudy, graph};
use casx_cluster::{Backend, Executed, Local};
use casx_study::{StudyObserver, StudyOptions, prepare};

struct Quiet;
impl StudyObserver for Quiet {}

fn tiny(out: std::path::PathBuf, model_dir: std::path::PathBuf) -> StudyOptions {
    StudyOptions {
        tiny: true,
        seed: Some(1),
        model_dir: Some(model_dir),
        ..StudyOptions::new(out)
    }
}

#[test]
fn the_local_backend_runs_the_sharded_graph_to_the_whole_studys_results() {
    let Some(models) = casx_testutil::encounter_model_dir() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let whole = tiny(dir.path().join("whole"), models.clone());
    casx_study::run(&whole, &Quiet).unwrap();

    let options = tiny(dir.path().join("graph"), models);
    let prepared = prepare(&options, true).unwrap();
    let graph = graph(&prepared, 2, SystemTime::now()).unwrap();
    assert!(graph.jobs.iter().any(|j| j.name.starts_with("merge-")));
    let backend = Local {
        executor: LocalStudy::new(options.clone()),
    };
    assert!(matches!(
        backend.execute(&graph, &Quiet),
        Ok(Executed::Finished)
    ));
    let outcome = backend.executor.outcome.lock().unwrap().take();
    assert!(outcome.is_some_and(|o| !o.rows.is_empty()));
    for file in [
        "results.csv",
        "alerting_profile.csv",
        "heading_histograms.csv",
    ] {
        assert!(
            std::fs::read(whole.out.join(file)).unwrap()
                == std::fs::read(options.out.join(file)).unwrap(),
            "{file} differs"
        );
    }
    // Done: nothing is left to run but the assembly.
    let again = casx_cluster::study::graph(&prepared, 2, SystemTime::now()).unwrap();
    assert_eq!(
        again
            .jobs
            .iter()
            .map(|j| j.name.as_str())
            .collect::<Vec<_>>(),
        ["assemble"]
    );
}
