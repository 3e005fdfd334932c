//! The face form's faces: which face of each obstacle a point is held on,
//! and how a chosen face moves when the trajectory shows a better one.
use super::FEASIBILITY_TOL;
use crate::task::Obstacle;
use crate::traj;

/// Faces of the face form already chosen, per obstacle and point.
pub(super) type Faces = std::collections::HashMap<(usize, traj::Along), (Vec<f64>, f64)>;

/// Where a face chosen for the point `at` is imposed: a point between two
/// steps puts the whole move on the free side, so both of its ends (the
/// initial state only when it is already there).
pub(super) fn face_ends(at: traj::Along) -> Vec<traj::Along> {
    match at {
        traj::Along::Between(0, ..) => vec![at, traj::Along::Step(1)],
        traj::Along::Between(t, ..) => vec![traj::Along::Step(t), traj::Along::Step(t + 1)],
        traj::Along::Step(_) => vec![at],
    }
}

/// The face [`Obstacle::separating_halfspace_of`] picks for the points `at` of
/// the trajectory `x`.
pub(super) fn face_of(obs: &Obstacle, x: &[f64], k: usize, at: &[traj::Along]) -> (Vec<f64>, f64) {
    let points: Vec<Vec<f64>> = at
        .iter()
        .map(|e| obs.point(|f| e.value(x, k, f)).unwrap_or_default())
        .collect();
    let refs: Vec<&[f64]> = points.iter().map(|q| q.as_slice()).collect();
    obs.separating_halfspace_of(&refs)
}

/// Moves each chosen box face to the face its points are farthest outside
/// of in the trajectory `x`, where that is farther than the chosen one
/// (by more than [`FEASIBILITY_TOL`]); whether any moved.
///
/// A face is chosen from the trajectory of the round that first found its
/// point inside the obstacle; the trajectory then moves, and a point held
/// on that face may by now be clear of the obstacle through another one,
/// by a margin (a gripper that went under an overhang in the obstacle-free
/// solution is held below it after it has left it sideways, and cannot
/// rise to the block it must grasp). Its face then follows it: `x` meets
/// the new face too, so the next round's objective is no worse, and the
/// point is free to move away from the face it was held on.
pub(super) fn refit_faces(faces: &mut Faces, obstacles: &[Obstacle], x: &[f64], k: usize) -> bool {
    move_faces(faces, obstacles, x, k, |now, _, best| {
        (best.1 >= -FEASIBILITY_TOL && best.1 > now + FEASIBILITY_TOL).then_some(best.0)
    })
}

/// Moves each chosen box face that the trajectory `x` breaks (by more than
/// [`FEASIBILITY_TOL`]) to the other face its points break least; whether
/// any moved. `x` is the solution with every face as an exact penalty:
/// it keeps the faces it can and breaks the ones no trajectory meets
/// together with the rest (a carried block held beside the pink one's
/// top while the goal puts it on top), so each broken face is traded for
/// its point's next best one, and the faces that held are kept.
pub(super) fn flip_broken_faces(faces: &mut Faces, obstacles: &[Obstacle], x: &[f64], k: usize) -> bool {
    move_faces(faces, obstacles, x, k, |now, best_other, _| {
        (now < -FEASIBILITY_TOL).then_some(best_other.0)
    })
}

/// One face per chosen point: `pick(now, best_other, best)` gets the slack
/// of the chosen face at the point's ends in `x` (the least over them),
/// the best other box face and the best face with theirs, and says which
/// face to move to (`None`: stay); whether any moved.
fn move_faces(
    faces: &mut Faces,
    obstacles: &[Obstacle],
    x: &[f64],
    k: usize,
    pick: impl Fn(f64, (usize, f64), (usize, f64)) -> Option<usize>,
) -> bool {
    let mut moved = false;
    for (&(o, at), face) in faces.iter_mut() {
        let Some(obs) = obstacles.get(o) else {
            continue;
        };
        let Some(points) = face_ends(at)
            .iter()
            .map(|e| obs.point(|f| e.value(x, k, f)))
            .collect::<Option<Vec<Vec<f64>>>>()
        else {
            continue;
        };
        let slack = |n: &[f64], b: f64| {
            points
                .iter()
                .map(|q| n.iter().zip(q).map(|(a, v)| a * v).sum::<f64>() - b)
                .fold(f64::INFINITY, f64::min)
        };
        let now = slack(&face.0, face.1);
        let all = obs.box_faces();
        let slacks: Vec<f64> = all.iter().map(|(n, b)| slack(n, *b)).collect();
        let best_of = |skip: bool| {
            (0..all.len())
                .filter(|&i| !(skip && all[i].0 == face.0 && all[i].1 == face.1))
                .map(|i| (i, slacks[i]))
                .max_by(|a, b| a.1.total_cmp(&b.1))
        };
        let (Some(best), Some(other)) = (best_of(false), best_of(true)) else {
            continue;
        };
        if let Some(i) = pick(now, other, best) {
            *face = all[i].clone();
            moved = true;
        }
    }
    moved
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_face_follows_its_point_out_through_another_face() {
        // An overhang x in (0.2, 0.6), y in (0.1, 0.3); one feature pair
        // (x, y) per step, 3 steps.
        let o = Obstacle::cuboid(vec![0, 1], vec![0.4, 0.2], vec![0.2, 0.1]);
        let below = (vec![0.0, -1.0], -0.1);
        let mut faces = Faces::default();
        faces.insert((0, traj::Along::Step(1)), below.clone());
        faces.insert((0, traj::Along::Step(2)), below.clone());
        // Step 1 has left the overhang sideways (x = 0.7, still held at
        // y = 0.1); step 2 is still under it.
        let x = [0.0, 0.0, 0.7, 0.1, 0.5, 0.05];
        assert!(refit_faces(&mut faces, std::slice::from_ref(&o), &x, 2));
        let (n, b) = &faces[&(0, traj::Along::Step(1))];
        assert_eq!(n, &vec![1.0, 0.0]);
        assert!((b - 0.6).abs() < 1e-12, "{b}");
        assert_eq!(faces[&(0, traj::Along::Step(2))], below);
        // Nothing left to move.
        assert!(!refit_faces(&mut faces, &[o], &x, 2));
    }

    #[test]
    fn a_broken_face_is_traded_for_its_point_s_next_best_and_met_faces_stay() {
        // The box beside a column, x in (-0.08, -0.01), y in (-0.1, 0.12);
        // both points held on its top face. Step 1 meets it (y = 0.15);
        // step 2 is put at the column's foot (0, 0.1), which breaks the top
        // and meets the inner side best.
        let o = Obstacle::cuboid(vec![0, 1], vec![-0.045, 0.01], vec![0.035, 0.11]);
        let top = (vec![0.0, 1.0], 0.12);
        let mut faces = Faces::default();
        faces.insert((0, traj::Along::Step(1)), top.clone());
        faces.insert((0, traj::Along::Step(2)), top.clone());
        let x = [0.0, 0.0, -0.05, 0.15, 0.0, 0.1];
        assert!(flip_broken_faces(&mut faces, std::slice::from_ref(&o), &x, 2));
        assert_eq!(faces[&(0, traj::Along::Step(1))], top);
        let (n, b) = &faces[&(0, traj::Along::Step(2))];
        assert_eq!(n, &vec![1.0, 0.0]);
        assert!((b + 0.01).abs() < 1e-12, "{b}");
        // Every face met: nothing moves.
        assert!(!flip_broken_faces(&mut faces, &[o], &x, 2));
    }
}
