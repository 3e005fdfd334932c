//! Obstacles: the shapes a planning problem keeps a point of the state out of,
//! and their geometry (containment, the separating face, the way off the centre).
use serde::{Deserialize, Serialize};

/// An obstacle: the point formed by `features` must stay outside the shape.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "lowercase")]
pub enum Obstacle {
    /// An axis-aligned box.
    Box {
        /// Feature indices forming the point (2 or 3).
        features: Vec<usize>,
        /// Box centre.
        center: Vec<f64>,
        /// Half side lengths.
        half_extents: Vec<f64>,
        /// When given (as many as `features`), the point is the difference
        /// `x[features] - x[relative_to]`: the shape moves with another
        /// object (a gripper kept out of a block). Default: none.
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        relative_to: Vec<usize>,
    },
    /// A sphere (a disc in 2-D).
    Sphere {
        /// Feature indices forming the point (2 or 3).
        features: Vec<usize>,
        /// Centre.
        center: Vec<f64>,
        /// Radius.
        radius: f64,
        /// As for a box.
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        relative_to: Vec<usize>,
    },
}

impl Obstacle {
    /// The features forming the point, the centre, and the half extent
    /// along each feature (a sphere's radius on every axis).
    pub fn axes(&self) -> (&[usize], &[f64], Vec<f64>) {
        match self {
            Obstacle::Box {
                features,
                center,
                half_extents,
                ..
            } => (features, center, half_extents.clone()),
            Obstacle::Sphere {
                features,
                center,
                radius,
                ..
            } => (features, center, vec![*radius; features.len()]),
        }
    }

    /// An absolute box.
    pub fn cuboid(features: Vec<usize>, center: Vec<f64>, half_extents: Vec<f64>) -> Obstacle {
        Obstacle::Box {
            features,
            center,
            half_extents,
            relative_to: vec![],
        }
    }

    /// An absolute sphere.
    pub fn sphere(features: Vec<usize>, center: Vec<f64>, radius: f64) -> Obstacle {
        Obstacle::Sphere {
            features,
            center,
            radius,
            relative_to: vec![],
        }
    }

    /// The same shape around the point `x[features] - x[relative_to]`.
    pub fn relative(self, relative_to: Vec<usize>) -> Obstacle {
        match self {
            Obstacle::Box {
                features,
                center,
                half_extents,
                ..
            } => Obstacle::Box {
                features,
                center,
                half_extents,
                relative_to,
            },
            Obstacle::Sphere {
                features,
                center,
                radius,
                ..
            } => Obstacle::Sphere {
                features,
                center,
                radius,
                relative_to,
            },
        }
    }

    /// The features subtracted from the point (empty: none).
    pub fn relative_to(&self) -> &[usize] {
        match self {
            Obstacle::Box { relative_to, .. } | Obstacle::Sphere { relative_to, .. } => relative_to,
        }
    }

    /// The point's coordinates, where feature `f` has value `value(f)`
    /// (`None` when a feature is missing).
    pub fn point(&self, value: impl Fn(usize) -> Option<f64>) -> Option<Vec<f64>> {
        (0..self.axes().0.len())
            .map(|j| self.coordinate(j, &value))
            .collect()
    }

    /// Coordinate `j` of the point, where feature `f` has value `value(f)`
    /// (`None` when a feature is missing).
    pub fn coordinate(&self, j: usize, value: impl Fn(usize) -> Option<f64>) -> Option<f64> {
        let (features, _, _) = self.axes();
        let v = value(*features.get(j)?)?;
        match self.relative_to().get(j) {
            Some(&r) => Some(v - value(r)?),
            None => Some(v),
        }
    }

    /// The half-space of the free space that the point `q` (the obstacle's
    /// coordinates, relative ones already subtracted) leaves `o` through most
    /// directly: for a box the nearest face, for a sphere the tangent plane at
    /// the projection of `q` (the `+` first axis at the centre). Returned as
    /// `(n, b)`, meaning `n' q >= b`. A convex restriction of the free space
    /// around `q`, exact on that face.
    pub fn separating_halfspace(&self, q: &[f64]) -> (Vec<f64>, f64) {
        self.separating_halfspace_of(&[q])
    }

    /// A box's faces as half-spaces `(n, b)` of its point `q` (free side
    /// `n . q >= b`), per axis the lower face then the upper one; none for
    /// a sphere.
    pub fn box_faces(&self) -> Vec<(Vec<f64>, f64)> {
        let Obstacle::Box { .. } = self else {
            return Vec::new();
        };
        let (_, center, half) = self.axes();
        (0..center.len())
            .flat_map(|j| [(j, -1.0), (j, 1.0)])
            .map(|(j, side)| {
                let mut n = vec![0.0; center.len()];
                n[j] = side;
                (n, side * center[j] + half[j])
            })
            .collect()
    }

    /// As [`Obstacle::separating_halfspace`] for several points that must all be on the
    /// free side (the two ends of a straight move): for a box the face that
    /// needs the smallest largest shift of the points, for a sphere the tangent
    /// plane at the projection of their mean.
    pub fn separating_halfspace_of(&self, points: &[&[f64]]) -> (Vec<f64>, f64) {
        let (_, center, half) = self.axes();
        let d = center.len();
        let mut n = vec![0.0; d];
        match self {
            Obstacle::Box { .. } => {
                // Face (j, side): side * (q_j - c_j) >= h_j.
                let shift = |j: usize, side: f64| {
                    points
                        .iter()
                        .map(|q| (half[j] - side * (q.get(j).copied().unwrap_or(0.0) - center[j])).max(0.0))
                        .fold(0.0, f64::max)
                };
                let faces = (0..d).flat_map(|j| [(j, -1.0), (j, 1.0)]);
                let (j, side) = faces
                    .min_by(|a, b| shift(a.0, a.1).total_cmp(&shift(b.0, b.1)))
                    .unwrap_or((0, 1.0));
                if let Some(v) = n.get_mut(j) {
                    *v = side;
                }
                let b = side * center.get(j).copied().unwrap_or(0.0) + half.get(j).copied().unwrap_or(0.0);
                (n, b)
            }
            Obstacle::Sphere { radius, .. } => {
                let m = points.len().max(1) as f64;
                let dir: Vec<f64> = (0..d)
                    .map(|j| {
                        points
                            .iter()
                            .map(|q| q.get(j).copied().unwrap_or(0.0))
                            .sum::<f64>()
                            / m
                            - center[j]
                    })
                    .collect();
                let len = dir.iter().map(|v| v * v).sum::<f64>().sqrt();
                if len > 1e-12 * radius.max(1e-300) {
                    n.iter_mut().zip(&dir).for_each(|(a, v)| *a = v / len);
                } else if let Some(v) = n.first_mut() {
                    *v = 1.0;
                }
                let b = n.iter().zip(center).map(|(a, c)| a * c).sum::<f64>() + radius;
                (n, b)
            }
        }
    }

    /// Whether the point whose feature `f` has value `value(f)` lies more
    /// than `tol` inside the shape (a missing feature: outside). `tol = 0`
    /// is strict containment; a positive `tol` accepts a point on a face
    /// met only to a solver's tolerance (a gripper touching the block it
    /// pushes).
    pub fn contains_by(&self, value: impl Fn(usize) -> Option<f64>, tol: f64) -> bool {
        let (features, center, half) = self.axes();
        let d = (0..features.len()).map(|j| self.coordinate(j, &value).map(|v| v - center[j]));
        match self {
            Obstacle::Box { .. } => d.zip(&half).all(|(v, h)| v.is_some_and(|v| v.abs() < *h - tol)),
            Obstacle::Sphere { radius, .. } => {
                let r = (radius - tol).max(0.0);
                d.map(|v| v.map_or(f64::INFINITY, |v| v * v)).sum::<f64>() < r * r
            }
        }
    }

    /// Whether the state `x` (one row of `k` features) lies strictly inside.
    pub fn contains_state(&self, x: &[f64]) -> bool {
        self.contains_by(|f| x.get(f).copied(), 0.0)
    }

    /// The ways off the centre for the point whose feature `f` has value
    /// `value(f)`: along a coordinate where the point sits at the
    /// obstacle's centre, its non-convex constraint has no gradient, and a
    /// local solver cannot tell that the point may leave that way (a block
    /// carried at table height through the middle of a box that reaches
    /// below the table can leave only sideways). Each coordinate within a
    /// thousandth of its extent of the centre's gets `(feature, shift)`: a
    /// tenth of the way out along it, on the side it already leans to.
    /// Empty when no coordinate is centred.
    pub fn off_centre_shifts(&self, value: impl Fn(usize) -> Option<f64>) -> Vec<(usize, f64)> {
        let (features, center, half) = self.axes();
        let Some(p) = self.point(value) else {
            return Vec::new();
        };
        (0..p.len())
            .filter(|&j| (p[j] - center[j]).abs() <= 1e-3 * half[j])
            .map(|j| {
                let side = if p[j] < center[j] { -1.0 } else { 1.0 };
                (features[j], side * 0.1 * half[j])
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_box_has_two_faces_per_axis_and_a_sphere_none() {
        let b = Obstacle::cuboid(vec![0, 1], vec![0.4, 0.2], vec![0.2, 0.1]);
        let f = b.box_faces();
        assert_eq!(f.len(), 4);
        // x <= 0.2 (left), x >= 0.6 (right), y <= 0.1, y >= 0.3.
        let want = [
            ([-1.0, 0.0], -0.2),
            ([1.0, 0.0], 0.6),
            ([0.0, -1.0], -0.1),
            ([0.0, 1.0], 0.3),
        ];
        for ((n, c), (wn, wc)) in f.iter().zip(want) {
            assert_eq!(n.as_slice(), &wn);
            assert!((c - wc).abs() < 1e-12, "{c} vs {wc}");
        }
        assert!(Obstacle::sphere(vec![0, 1], vec![0.0, 0.0], 1.0)
            .box_faces()
            .is_empty());
    }

    #[test]
    fn a_box_point_leaves_through_its_nearest_face() {
        let b = Obstacle::cuboid(vec![0, 1], vec![1.0, 0.0], vec![0.2, 0.5]);
        // Nearer the left face than the others.
        assert_eq!(b.separating_halfspace(&[0.9, 0.1]), (vec![-1.0, 0.0], -0.8));
        // Nearer the top.
        assert_eq!(b.separating_halfspace(&[1.0, 0.45]), (vec![0.0, 1.0], 0.5));
    }

    #[test]
    fn a_move_gets_the_face_both_ends_need_least_shifting() {
        let b = Obstacle::cuboid(vec![0, 1], vec![1.0, 0.0], vec![0.2, 0.5]);
        // From left of the box to over its right part: going over the top
        // costs 0.1 (the first end) against 0.25 and more for the sides.
        let (n, c) = b.separating_halfspace_of(&[&[0.75, 0.4], &[1.1, 0.45]]);
        assert_eq!((n, c), (vec![0.0, 1.0], 0.5));
        // Both ends already beyond the right face: that face, no shift.
        let (n, c) = b.separating_halfspace_of(&[&[1.3, 0.0], &[1.25, 0.3]]);
        assert_eq!((n, c), (vec![1.0, 0.0], 1.2));
    }

    #[test]
    fn a_sphere_gives_its_tangent_plane() {
        let s = Obstacle::sphere(vec![0, 1], vec![0.0, 0.0], 1.0);
        let (n, c) = s.separating_halfspace(&[0.0, 0.5]);
        assert_eq!((n, c), (vec![0.0, 1.0], 1.0));
        // At the centre: the first axis.
        let (n, c) = s.separating_halfspace(&[0.0, 0.0]);
        assert_eq!((n, c), (vec![1.0, 0.0], 1.0));
    }

    #[test]
    fn containment_is_strict_and_the_tolerance_shrinks_the_shape() {
        let b = Obstacle::cuboid(vec![0, 1], vec![0.0, 0.0], vec![0.1, 0.2]);
        assert!(b.contains_state(&[0.05, 0.1]));
        assert!(!b.contains_state(&[0.1, 0.0]), "a point on a face is outside");
        assert!(!b.contains_state(&[0.0]), "a missing feature is outside");
        assert!(!b.contains_by(|f| [0.099, 0.0].get(f).copied(), 0.01));
        let s = Obstacle::sphere(vec![0, 1], vec![0.0, 0.0], 0.1);
        assert!(s.contains_state(&[0.05, 0.05]));
        assert!(!s.contains_state(&[0.08, 0.08]));
    }

    #[test]
    fn a_point_is_shifted_along_each_coordinate_it_is_centred_on() {
        let b = Obstacle::cuboid(vec![2, 3], vec![1.0, 0.0], vec![0.5, 0.2]);
        let at = |p: [f64; 2]| move |f: usize| p.get(f.wrapping_sub(2)).copied();
        assert_eq!(
            b.off_centre_shifts(at([1.0, 0.0])),
            vec![(2, 0.1 * 0.5), (3, 0.1 * 0.2)]
        );
        assert_eq!(
            b.off_centre_shifts(at([1.0, -1e-5])),
            vec![(2, 0.1 * 0.5), (3, -0.1 * 0.2)]
        );
        // Off the centre along the first axis, centred along the second.
        assert_eq!(b.off_centre_shifts(at([1.1, 0.0])), vec![(3, 0.1 * 0.2)]);
        assert_eq!(b.off_centre_shifts(at([1.1, 0.3])), vec![]);
    }
}
