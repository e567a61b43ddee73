//! The readings-level Monte Carlo runs the `Paper` model in SIMD lanes (`PaperBatch`, chunks of
//! trials); its errors are those of the trial-by-trial path (`run_selected`) bit for bit, for
//! every turntable-error model, every choice of methods and a trial count that leaves a part
//! chunk.

use sins_lab::experiment::{
    run_selected, trial_scenario, Method, MethodSet, Mode, PaperConditions, TableErrorModel,
};
use sins_lab::montecarlo::paper_trials;

#[test]
fn batched_trials_equal_the_trial_by_trial_path() {
    let c = PaperConditions {
        mode: Mode::Readings,
        ..Default::default()
    };
    let trials = 150; // two chunks of 64 and a part chunk
    for model in [
        TableErrorModel::None,
        TableErrorModel::PerTurn,
        TableErrorModel::Encoder,
    ] {
        let paper = MethodSet::from(Method::Paper);
        for selected in [
            paper,
            MethodSet::of(&[Method::TwoVector, Method::Paper]),
            MethodSet::of(&[Method::TwoVector, Method::Consistent]),
            MethodSet::ALL,
        ] {
            let batched = paper_trials(&c, model, trials, selected).unwrap();
            assert_eq!(batched.len(), trials as usize);
            for (k, got) in batched.iter().enumerate() {
                // Every method of a few trials; the Paper model of all of them.
                if k % 37 != 0 && selected != paper {
                    continue;
                }
                let (sc, s) = trial_scenario(&c, model, k as u64).unwrap();
                let want = run_selected(&c, &sc, &s, selected).unwrap();
                assert_eq!(got, &want, "{model:?} {selected:?} trial {k}");
            }
        }
    }
}
