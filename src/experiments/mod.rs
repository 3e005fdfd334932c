//! The paper's three experiments end to end: expert demonstrations from the
//! simulators, segmentation, training, planning, execution in the
//! simulator, and the paper's scores with bootstrapped confidence intervals.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::envs::{self, Task};
use crate::learn::{self, ModeModel, TrainOutcome, TrainSettings};
use crate::plan::{self, PlanSettings};
use crate::segment::{self, SegmentCount, SegmentSettings};
use crate::task::DemoSet;

mod cache;
mod closed_loop;
pub mod figures;

pub use cache::PlanCache;
pub use closed_loop::{
    closed_loop_png, disturbed_conditions, evaluate_loop, evaluate_loop_cached, loop_table, LoopComparison,
    REPLAN_BUDGET,
};

/// Format tag of a results file.
pub const RESULTS_FORMAT: &str = "modeplan.results/1";

/// Why an experiment could not run.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ExperimentError {
    /// The simulator refused.
    #[error("simulator: {0}")]
    Env(#[from] envs::EnvError),
    /// Segmentation failed.
    #[error("segmentation: {0}")]
    Segment(#[from] segment::SegmentError),
    /// Training failed.
    #[error("training: {0}")]
    Learn(#[from] learn::LearnError),
    /// Planning setup failed (not an infeasible trial, which scores 0).
    #[error("planning: {0}")]
    Plan(#[from] plan::PlanError),
    /// Bad arguments.
    #[error("{0}")]
    Invalid(String),
}

/// One condition's results (an entry of `modeplan.results/1`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConditionResult {
    /// `multireach`, `pick-obstacle` or `block2d-stack`.
    pub task: String,
    /// Number of goals (multireach only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goals: Option<usize>,
    /// Trials run.
    pub trials: usize,
    /// Mean per-trial score.
    pub success: f64,
    /// Bootstrapped 95% confidence interval of the mean.
    pub ci95: [f64; 2],
    /// Median planning time per trial.
    pub median_plan_ms: f64,
    /// Median nodes expanded per trial.
    pub median_nodes: f64,
    /// Trials whose planning failed, with the reason (`seed: reason`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub failures: Vec<String>,
    /// How the mode sequence was obtained: `"breadth-first"`, `"best-first"` or `"sequence"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub search: Option<String>,
    /// The obstacle formulation (for tasks with obstacles).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub obstacle_form: Option<String>,
    /// Most nodes one trial expanded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_nodes: Option<f64>,
    /// Longest planning time of one trial.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_plan_ms: Option<f64>,
    /// `"open"` or `"closed"` for a closed-loop comparison's conditions.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub r#loop: Option<String>,
    /// The disturbance's name (absent when none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub disturbance: Option<String>,
    /// The mode sequences the trials' plans took, each with how many
    /// trials took it, most often first (ties by sequence); open-loop
    /// conditions that plan only.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub plans: Vec<SequenceCount>,
    /// The median of the plans' branch-and-bound gaps
    /// ([`crate::task::PlanStats::mip_gap`]), when some plan has one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub median_mip_gap: Option<f64>,
    /// The backend that solved each plan's last node (`stats.backend`:
    /// `sqp`, or `bnb` where the non-convex form fell back to branch and
    /// bound), with how many trials' plans it solved; open-loop conditions
    /// that plan only.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub backends: std::collections::BTreeMap<String, usize>,
}

/// A mode sequence and how many trials' plans took it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SequenceCount {
    /// The plan's modes, as indices into the models' union.
    pub sequence: Vec<usize>,
    /// Trials whose plan took it.
    pub trials: usize,
}

/// The sequences of `plans` counted, most often first, ties by sequence.
fn count_sequences(plans: impl IntoIterator<Item = Vec<usize>>) -> Vec<SequenceCount> {
    let mut counts: std::collections::BTreeMap<Vec<usize>, usize> = Default::default();
    for s in plans {
        *counts.entry(s).or_default() += 1;
    }
    let mut v: Vec<SequenceCount> = counts
        .into_iter()
        .map(|(sequence, trials)| SequenceCount { sequence, trials })
        .collect();
    v.sort_by(|a, b| b.trials.cmp(&a.trials).then_with(|| a.sequence.cmp(&b.sequence)));
    v
}

/// A results file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Results {
    /// Always [`RESULTS_FORMAT`].
    pub format: String,
    /// The conditions.
    pub conditions: Vec<ConditionResult>,
}

/// Percentile bootstrap (2000 resamples, seeded) of the mean's 95% interval.
pub fn bootstrap_ci(scores: &[f64], seed: u64) -> [f64; 2] {
    if scores.is_empty() {
        return [f64::NAN, f64::NAN];
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = scores.len();
    let mut means: Vec<f64> = (0..2000)
        .map(|_| (0..n).map(|_| scores[rng.random_range(0..n)]).sum::<f64>() / n as f64)
        .collect();
    means.sort_by(f64::total_cmp);
    [means[49], means[1949]]
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

pub use crate::learn::continuity;

/// Demonstrations of a training task from the experts of `style`,
/// segmented (`segments`: `Some(1)` for one mode, `Some(K)` fixed, `None`
/// automatic).
pub fn demos(
    task: &str,
    n: usize,
    seed: u64,
    segments: Option<usize>,
    style: &envs::ExpertStyle,
) -> Result<DemoSet, ExperimentError> {
    let mut set = envs::make_demos_with(task, n, seed, style)?;
    match segments {
        Some(1) => set
            .demos
            .iter_mut()
            .for_each(|d| d.switch_times = Some(Vec::new())),
        _ => {
            let settings = SegmentSettings {
                count: segments.map_or(SegmentCount::Auto, SegmentCount::Fixed),
                ..SegmentSettings::default()
            };
            segment::segment_demos(&mut set, &settings)?;
        }
    }
    Ok(set)
}

/// Trains a model on demonstrations.
pub fn train(set: &DemoSet, settings: &TrainSettings) -> Result<TrainOutcome, ExperimentError> {
    Ok(learn::train(set, settings)?)
}

/// What a trial's plan was: its sequence, branch-and-bound gap and backend.
type PlanRecord = (Vec<usize>, Option<f64>, &'static str);

/// One trial: score, planning ms, nodes expanded, failure reason, and the
/// plan's record.
type TrialRun = (f64, f64, f64, Option<String>, Option<PlanRecord>);

/// Plans and executes `trials` seeded trials of `task` (seeds `seed`,
/// `seed + 1`, ...) with the given models, deterministically. With
/// `settings.parallel` (the default) the trials run one after another and
/// each plan's search uses every core, so a plan's time is its own (two
/// plans at once would each take about twice as long); otherwise the
/// trials run in parallel.
pub fn evaluate(
    task: Task,
    models: &[ModeModel],
    trials: usize,
    seed: u64,
    settings: &PlanSettings,
    progress: Option<&indicatif::ProgressBar>,
) -> Result<ConditionResult, ExperimentError> {
    evaluate_cached(task, models, (trials, seed), settings, progress, None)
}

/// [`evaluate`], taking each trial's first plan from `cache` when it holds
/// it and keeping the plans it makes there ([`PlanCache`]).
pub fn evaluate_cached(
    task: Task,
    models: &[ModeModel],
    (trials, seed): (usize, u64),
    settings: &PlanSettings,
    progress: Option<&indicatif::ProgressBar>,
    cache: Option<&PlanCache>,
) -> Result<ConditionResult, ExperimentError> {
    if trials == 0 {
        return Err(ExperimentError::Invalid("trials must be at least 1".into()));
    }
    // A model that cannot be planned with the task's settings fails the
    // condition, not each trial.
    plan::check_segment_lengths(models, settings.segment_lengths)?;
    let scope = cache::scope(cache, task, models, settings);
    let run = |i: u64| -> Result<TrialRun, ExperimentError> {
        let s = seed.wrapping_add(i);
        let trial = envs::sample_trial(task, s)?;
        let out = match cache::first_plan(scope.as_ref(), s, models, &trial.problem, settings) {
            (Ok(p), ms) => {
                let o = envs::execute(&trial, &p.states)?;
                let plan = Some((p.mode_sequence.clone(), p.stats.mip_gap, p.stats.backend.name()));
                (o.score, ms, p.stats.nodes_expanded as f64, None, plan)
            }
            (Err(e), ms) => (0.0, ms, f64::NAN, Some(format!("{s}: {e}")), None),
        };
        if let Some(b) = progress {
            b.inc(1);
        }
        Ok(out)
    };
    let runs: Vec<Result<TrialRun, ExperimentError>> = if settings.parallel {
        (0..trials as u64).map(run).collect()
    } else {
        (0..trials as u64).into_par_iter().map(run).collect()
    };
    let mut scores = Vec::new();
    let mut ms = Vec::new();
    let mut nodes = Vec::new();
    let mut failures = Vec::new();
    let mut sequences = Vec::new();
    let mut gaps = Vec::new();
    let mut backends = std::collections::BTreeMap::new();
    for r in runs {
        let (sc, t, n, f, plan) = r?;
        if let Some((seq, gap, backend)) = plan {
            sequences.push(seq);
            gaps.extend(gap);
            *backends.entry(backend.to_string()).or_insert(0) += 1;
        }
        scores.push(sc);
        ms.push(t);
        if n.is_finite() {
            nodes.push(n);
        }
        failures.extend(f);
    }
    let success = scores.iter().sum::<f64>() / scores.len() as f64;
    Ok(ConditionResult {
        task: task.name().to_string(),
        goals: goals_of(task),
        trials,
        success,
        ci95: bootstrap_ci(&scores, seed),
        max_plan_ms: ms.iter().copied().reduce(f64::max),
        median_plan_ms: median(&mut ms),
        max_nodes: nodes.iter().copied().reduce(f64::max),
        median_nodes: median(&mut nodes),
        failures,
        search: Some(search_name(task, settings)?),
        obstacle_form: obstacle_form_name(task, settings)?,
        r#loop: None,
        disturbance: None,
        plans: count_sequences(sequences),
        median_mip_gap: (!gaps.is_empty()).then(|| median(&mut gaps)),
        backends,
    })
}

/// A condition's `goals` field: the number of goals for multireach.
fn goals_of(task: Task) -> Option<usize> {
    match task {
        Task::Multireach { goals } => Some(goals),
        _ => None,
    }
}

/// How a task's problems obtain their mode sequence, as results name it:
/// `sequence` (given), else the settings' order (`breadth-first` or
/// `best-first`).
pub fn search_name(task: Task, settings: &PlanSettings) -> Result<String, ExperimentError> {
    Ok(match envs::sample_trial(task, 0)?.problem.search {
        crate::task::Search::Bfs { .. } => settings.order.name(),
        crate::task::Search::Sequence { .. } => "sequence",
    }
    .to_string())
}

/// The name of the obstacle form the task's problems are solved in
/// ([`ObstacleForm::for_obstacles`](crate::plan::ObstacleForm::for_obstacles)), when they have obstacles.
pub fn obstacle_form_name(task: Task, settings: &PlanSettings) -> Result<Option<String>, ExperimentError> {
    let obstacles = envs::sample_trial(task, 0)?.problem.obstacles;
    let form = settings.obstacle_form.for_obstacles(&obstacles);
    Ok((!obstacles.is_empty()).then(|| form.name().to_string()))
}

/// The models a test task plans with, matched to its problems' features
/// by [`plan::match_models`]: the block2d-stack problems name their
/// features and lift one-block models to both blocks (`"lift": {"block":
/// ["orange", "pink"]}`), as any user's problem file can; a model whose
/// features differ from the task's world otherwise is an error.
pub fn prepare_models(task: Task, models: &[ModeModel]) -> Result<Vec<ModeModel>, ExperimentError> {
    let mut problem = envs::sample_trial(task, 0)?.problem;
    let target = envs::feature_names(task);
    if problem.lift.is_none() {
        if let Some(m) = models.iter().find(|m| m.features != target) {
            return Err(ExperimentError::Invalid(format!(
                "the model's features {:?} do not match the {} world's {:?}",
                m.features,
                task.name(),
                target
            )));
        }
    }
    problem.features.get_or_insert(target);
    Ok(plan::match_models(models, &problem)?.into_owned())
}

/// Settings of a full reproduction.
#[derive(Debug, Clone, PartialEq)]
pub struct ReproduceSettings {
    /// Trials per condition.
    pub trials: usize,
    /// Seed of the demonstrations and the trials.
    pub seed: u64,
    /// Show progress bars.
    pub progress: bool,
}

impl Default for ReproduceSettings {
    fn default() -> Self {
        ReproduceSettings {
            trials: 100,
            seed: 0,
            progress: false,
        }
    }
}

/// The trained models of the three experiments (or why training failed).
#[derive(Debug, Clone, PartialEq)]
pub struct TrainedModels {
    /// Reach (1 mode).
    pub reach: Result<ModeModel, String>,
    /// Pick (5 modes).
    pub pick: Result<ModeModel, String>,
    /// 2-D pick and 2-D push.
    pub block2d: Result<(ModeModel, ModeModel), String>,
}

/// The 2-D pair's training settings: [`TrainSettings::default`] with
/// continuity as a fixed constraint (the paper gives it for the 2-D tasks,
/// and `modeplan train --fixed-continuity` adds the same).
pub fn block2d_train_settings(features: &[String]) -> TrainSettings {
    TrainSettings {
        fixed: vec![continuity(features)],
        ..TrainSettings::default()
    }
}

/// The demonstrations `reproduce` trains `task`'s model on, from the
/// demonstration seed `seed`:
/// - `reach`: 5 from the realistic experts (`modeplan demos`' default), one
///   mode, as the paper's Reach;
/// - `pick`: 5 from the realistic experts, segmented automatically, as
///   `modeplan demos --task pick --n 5` and `modeplan train` do;
/// - `block2d-pick`, `block2d-push`: 5 from the realistic experts,
///   segmented automatically, as `modeplan demos --task block2d-pick --n 5`
///   and `modeplan train` do.
pub fn training_demos(task: &str, seed: u64) -> Result<DemoSet, ExperimentError> {
    let real = envs::ExpertStyle::default();
    match task {
        "reach" => demos(task, 5, seed, Some(1), &real),
        "pick" => demos(task, 5, seed, None, &real),
        _ => demos(task, 5, seed, None, &real),
    }
}

/// Trains the models of the three experiments from the built-in experts
/// ([`training_demos`]): Reach and Pick with [`TrainSettings::default`],
/// the 2-D pair with the same and continuity fixed
/// ([`block2d_train_settings`]). A model whose training
/// fails is reported, not fatal: its conditions score 0 with the reason.
pub fn train_all(seed: u64) -> TrainedModels {
    let default = |task: &str| {
        training_demos(task, seed)
            .and_then(|set| train(&set, &TrainSettings::default()))
            .map(|o| o.model)
            .map_err(|e| e.to_string())
    };
    let (reach, pick) = (default("reach"), default("pick"));
    let block2d = (|| -> Result<(ModeModel, ModeModel), ExperimentError> {
        let pick2d_set = training_demos("block2d-pick", seed)?;
        let push2d_set = training_demos("block2d-push", seed)?;
        let s2d = block2d_train_settings(&pick2d_set.features);
        Ok((train(&pick2d_set, &s2d)?.model, train(&push2d_set, &s2d)?.model))
    })()
    .map_err(|e| e.to_string());
    TrainedModels { reach, pick, block2d }
}

/// The conditions of the paper's figure 5, with the models each uses (or
/// why there are none).
pub fn conditions(models: &TrainedModels) -> Vec<(Task, Result<Vec<ModeModel>, String>)> {
    let mut c: Vec<(Task, Result<Vec<ModeModel>, String>)> = [1, 2, 4, 8]
        .into_iter()
        .map(|g| {
            (
                Task::Multireach { goals: g },
                models.reach.clone().map(|m| vec![m]),
            )
        })
        .collect();
    c.push((Task::PickObstacle, models.pick.clone().map(|m| vec![m])));
    c.push((
        Task::Block2dStack,
        models.block2d.clone().map(|(a, b)| vec![a, b]),
    ));
    c
}

/// The result of a condition that could not run (every trial scores 0).
pub fn failed_condition(task: Task, trials: usize, reason: &str) -> ConditionResult {
    ConditionResult {
        task: task.name().to_string(),
        goals: goals_of(task),
        trials,
        success: 0.0,
        ci95: [0.0, 0.0],
        median_plan_ms: f64::NAN,
        median_nodes: f64::NAN,
        failures: vec![format!("not run: {reason}")],
        search: None,
        obstacle_form: None,
        max_nodes: None,
        max_plan_ms: None,
        r#loop: None,
        disturbance: None,
        plans: Vec::new(),
        median_mip_gap: None,
        backends: Default::default(),
    }
}

/// Writes `results` as `modeplan.results/1` JSON to `path`.
pub fn write_results(results: &Results, path: &std::path::Path) -> Result<(), ExperimentError> {
    let text = serde_json::to_string_pretty(results)
        .map_err(|e| ExperimentError::Invalid(format!("results cannot be written: {e}")))?;
    std::fs::write(path, text + "\n")
        .map_err(|e| ExperimentError::Invalid(format!("{}: {e}", path.display())))
}

/// Formats results as the table `reproduce` prints.
pub fn table(results: &Results) -> String {
    let mut s = format!(
        "{:<22} {:>6} {:>8} {:>17} {:>14} {:>7}\n",
        "condition", "trials", "success", "95% CI", "median plan ms", "nodes"
    );
    for c in &results.conditions {
        let name = match c.goals {
            Some(g) => format!("{} ({g} goals)", c.task),
            None => c.task.clone(),
        };
        s += &format!(
            "{:<22} {:>6} {:>8.3} {:>17} {:>14.2} {:>7}\n",
            name,
            c.trials,
            c.success,
            format!("[{:.3}, {:.3}]", c.ci95[0], c.ci95[1]),
            c.median_plan_ms,
            c.median_nodes
        );
    }
    // Branch and bound's gap, where a plan has one: how far from proven
    // each condition's median plan is.
    for (task, gap) in results
        .conditions
        .iter()
        .filter_map(|c| c.median_mip_gap.map(|g| (&c.task, g)))
    {
        s += &format!("{task}: median branch-and-bound gap {:.1} %\n", 100.0 * gap);
    }
    // Where more than one backend solved a condition's plans (the
    // non-convex form's fallback to branch and bound), how many each.
    for c in results.conditions.iter().filter(|c| c.backends.len() > 1) {
        let counts: Vec<String> = c.backends.iter().map(|(b, n)| format!("{b} {n}")).collect();
        s += &format!("{}: plans solved by {}\n", c.task, counts.join(", "));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_states_the_median_gap_where_branch_and_bound_gave_one() {
        let mut r = Results {
            format: RESULTS_FORMAT.to_string(),
            conditions: vec![ConditionResult {
                task: "block2d-stack".into(),
                goals: None,
                trials: 2,
                success: 1.0,
                ci95: [1.0, 1.0],
                median_plan_ms: 3.0,
                max_plan_ms: Some(4.0),
                median_nodes: 1.0,
                max_nodes: Some(1.0),
                search: None,
                obstacle_form: None,
                r#loop: None,
                disturbance: None,
                failures: Vec::new(),
                plans: Vec::new(),
                median_mip_gap: Some(0.5089),
                backends: Default::default(),
            }],
        };
        assert!(
            table(&r).contains("block2d-stack: median branch-and-bound gap 50.9 %"),
            "{}",
            table(&r)
        );
        r.conditions[0].median_mip_gap = None;
        assert!(!table(&r).contains("gap"), "{}", table(&r));
        // One backend for every plan: no line; two: their counts.
        r.conditions[0].backends = [("sqp".to_string(), 20)].into();
        assert!(!table(&r).contains("solved by"), "{}", table(&r));
        r.conditions[0].backends = [("sqp".to_string(), 17), ("bnb".to_string(), 3)].into();
        assert!(
            table(&r).contains("block2d-stack: plans solved by bnb 3, sqp 17"),
            "{}",
            table(&r)
        );
    }

    #[test]
    fn sequences_are_counted_most_often_first_ties_by_sequence() {
        let c = count_sequences([vec![4, 5, 0, 1], vec![2, 3], vec![4, 5, 0, 1], vec![0, 1]]);
        let pairs: Vec<(Vec<usize>, usize)> = c.into_iter().map(|s| (s.sequence, s.trials)).collect();
        assert_eq!(
            pairs,
            vec![(vec![4, 5, 0, 1], 2), (vec![0, 1], 1), (vec![2, 3], 1)]
        );
        assert!(count_sequences(Vec::<Vec<usize>>::new()).is_empty());
    }
}
