//! First plans shared by the conditions of one run ([`PlanCache`]).
use std::collections::HashMap;
use std::sync::Mutex;
use std::time::Instant;

use crate::envs::Task;
use crate::learn::ModeModel;
use crate::plan::{self, PlanSettings};
use crate::task::{Plan, PlanningProblem};

/// A trial's first plan (or why there is none) and its planning time in ms.
pub type FirstPlan = (Result<Plan, String>, f64);

/// The first plan of each trial, made once per run. `reproduce`'s
/// undisturbed condition and the disturbed conditions of the same task plan
/// the very same trials with the same models and settings, and the search
/// is deterministic (the same plan whatever the thread count), so the later
/// conditions reuse the plan, with its planning time as measured when it
/// was made. A plan is reused only for the same task, trial seed, planner
/// settings and models.
#[derive(Debug, Default)]
pub struct PlanCache {
    plans: Mutex<HashMap<String, FirstPlan>>,
}

impl PlanCache {
    /// An empty cache.
    pub fn new() -> PlanCache {
        PlanCache::default()
    }

    /// Number of plans held.
    pub fn len(&self) -> usize {
        self.plans.lock().map_or(0, |m| m.len())
    }

    /// Whether no plan is held.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// One condition's view of a cache: the part of the key its trials share
/// (task, settings and models), formatted once.
pub(super) struct Scope<'a> {
    cache: &'a PlanCache,
    prefix: String,
}

/// The scope of `task` planned with `models` and `settings` in `cache`.
pub(super) fn scope<'a>(
    cache: Option<&'a PlanCache>,
    task: Task,
    models: &[ModeModel],
    settings: &PlanSettings,
) -> Option<Scope<'a>> {
    cache.map(|cache| Scope {
        cache,
        prefix: format!("{task:?}|{settings:?}|{models:?}"),
    })
}

/// The first plan of trial `seed`: from the scope's cache when it holds it,
/// else planned now (and kept there).
pub(super) fn first_plan(
    scope: Option<&Scope<'_>>,
    seed: u64,
    models: &[ModeModel],
    problem: &PlanningProblem,
    settings: &PlanSettings,
) -> FirstPlan {
    let key = scope.map(|sc| format!("{}|{seed}", sc.prefix));
    if let (Some(sc), Some(k)) = (scope, key.as_ref()) {
        if let Some(hit) = sc.cache.plans.lock().ok().and_then(|m| m.get(k).cloned()) {
            return hit;
        }
    }
    let start = Instant::now();
    let r = plan::plan(models, problem, settings).map_err(|e| e.to_string());
    let out = (r, start.elapsed().as_secs_f64() * 1e3);
    if let (Some(sc), Some(k)) = (scope, key) {
        if let Ok(mut m) = sc.cache.plans.lock() {
            m.insert(k, out.clone());
        }
    }
    out
}
