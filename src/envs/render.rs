//! PNG pictures of trials (like the paper's figures 1 and 6): top and side
//! views with the trajectory, blocks, goals and obstacles.
use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::block2d::{Block2dScene, BLOCK, GRIPPER};
use super::pick::{PickScene, BLOCK_HALF, MAT_HALF, OBSTACLE_HALF};
use super::reach::{ReachScene, TOLERANCE};
use super::{EnvError, Scene, Trial};

fn register() {
    crate::plot::register_font();
}

const ORANGE: RGBColor = RGBColor(240, 140, 30);
const PINK: RGBColor = RGBColor(230, 110, 180);
const GRAY: RGBColor = RGBColor(150, 150, 150);
const MAT: RGBColor = RGBColor(60, 180, 75);
const GRIP: RGBColor = RGBColor(40, 90, 200);

/// One thing to draw in a panel, in data coordinates.
enum Item {
    Line(Vec<(f64, f64)>, RGBColor),
    Dots(Vec<(f64, f64)>, RGBColor),
    Rect((f64, f64), (f64, f64), RGBColor, bool),
    Ring((f64, f64), f64, RGBColor),
}

fn err<E: std::fmt::Display>(e: E) -> EnvError {
    EnvError::Render(e.to_string())
}

fn panel(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    title: &str,
    x: (f64, f64),
    y: (f64, f64),
    labels: (&str, &str),
    items: &[Item],
) -> Result<(), EnvError> {
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(35)
        .y_label_area_size(50)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(labels.0)
        .y_desc(labels.1)
        .light_line_style(WHITE)
        .draw()
        .map_err(err)?;
    for item in items {
        match item {
            Item::Line(p, c) => {
                // Segment by segment: a wide polyline that doubles back on
                // itself would get a long miter spike.
                chart
                    .draw_series(
                        p.windows(2)
                            .map(|w| PathElement::new(vec![w[0], w[1]], c.stroke_width(2))),
                    )
                    .map_err(err)?;
            }
            Item::Dots(p, c) => {
                chart
                    .draw_series(p.iter().map(|&q| Circle::new(q, 3, c.filled())))
                    .map_err(err)?;
            }
            Item::Rect(a, b, c, filled) => {
                let style = if *filled {
                    c.mix(0.8).filled()
                } else {
                    c.stroke_width(2)
                };
                chart
                    .draw_series(std::iter::once(Rectangle::new([*a, *b], style)))
                    .map_err(err)?;
            }
            Item::Ring(c0, r, c) => {
                let ring: Vec<(f64, f64)> = (0..=48)
                    .map(|i| {
                        let a = i as f64 / 48.0 * std::f64::consts::TAU;
                        (c0.0 + r * a.cos(), c0.1 + r * a.sin())
                    })
                    .collect();
                chart
                    .draw_series(LineSeries::new(ring, c.stroke_width(2)))
                    .map_err(err)?;
            }
        }
    }
    Ok(())
}

fn col(states: &[Vec<f64>], a: usize, b: usize) -> Vec<(f64, f64)> {
    states
        .iter()
        .filter(|s| s.len() > a.max(b))
        .map(|s| (s[a], s[b]))
        .collect()
}

fn square(c: (f64, f64), h: (f64, f64), color: RGBColor, filled: bool) -> Item {
    Item::Rect((c.0 - h.0, c.1 - h.1), (c.0 + h.0, c.1 + h.1), color, filled)
}

/// Draw a trial and a trajectory through it (e.g. an executed plan) to a PNG.
pub fn render_png(trial: &Trial, states: &[Vec<f64>], path: &Path) -> Result<(), EnvError> {
    let k = trial.problem.initial.len();
    if let Some((row, r)) = states.iter().enumerate().find(|(_, r)| r.len() != k) {
        return Err(EnvError::InvalidState {
            row,
            reason: format!("{} numbers, expected {k}", r.len()),
        });
    }
    register();
    let root = BitMapBackend::new(path, (1100, 520)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let title = format!("{} (seed {})", trial.task.name(), trial.seed);
    let root = root.titled(&title, ("sans-serif", 24)).map_err(err)?;
    match &trial.scene {
        Scene::Reach(s) => reach(&root, s, states)?,
        Scene::Pick(s) => pick(&root, s, states)?,
        Scene::Block2d(s) => block2d(&root, s, states)?,
    }
    root.present().map_err(err)
}

fn reach(
    root: &DrawingArea<BitMapBackend<'_>, Shift>,
    s: &ReachScene,
    states: &[Vec<f64>],
) -> Result<(), EnvError> {
    let panels = root.split_evenly((1, 2));
    for (area, (a, name)) in panels.iter().zip([(1, "top view"), (2, "side view")]) {
        let lo = |i: usize| s.start[i] - 0.2;
        let hi = |i: usize| s.start[i] + 0.2;
        let mut items = vec![
            Item::Line(col(states, 0, a), GRIP),
            Item::Dots(col(states, 0, a), GRIP),
            square((s.start[0], s.start[a]), (0.006, 0.006), GRAY, true),
        ];
        for g in &s.goals {
            items.push(Item::Ring((g[0], g[a]), TOLERANCE, MAT));
            items.push(Item::Dots(vec![(g[0], g[a])], MAT));
        }
        let ylab = if a == 1 { "y (m)" } else { "z (m)" };
        panel(
            area,
            name,
            (lo(0), hi(0)),
            (lo(a), hi(a)),
            ("x (m)", ylab),
            &items,
        )?;
    }
    Ok(())
}

fn pick(
    root: &DrawingArea<BitMapBackend<'_>, Shift>,
    s: &PickScene,
    states: &[Vec<f64>],
) -> Result<(), EnvError> {
    let panels = root.split_evenly((1, 2));
    for (area, (a, name)) in panels.iter().zip([(1, "top view"), (2, "side view")]) {
        let mut items = vec![];
        if a == 1 {
            items.push(square((0.0, 0.0), (0.6, 0.6), RGBColor(235, 225, 205), true));
        } else {
            items.push(Item::Rect(
                (-0.6, -0.05),
                (0.6, 0.0),
                RGBColor(200, 185, 160),
                true,
            ));
        }
        if let Some(c) = s.obstacle {
            items.push(square(
                (c[0], c[a]),
                (OBSTACLE_HALF[0], OBSTACLE_HALF[a]),
                GRAY,
                true,
            ));
        }
        items.push(square(
            (s.block[0], s.block[a]),
            (BLOCK_HALF, BLOCK_HALF),
            ORANGE,
            false,
        ));
        if let Some(last) = states.last().filter(|l| l.len() >= 7) {
            items.push(square(
                (last[3], last[3 + a]),
                (BLOCK_HALF, BLOCK_HALF),
                ORANGE,
                true,
            ));
        }
        let mat_h = if a == 1 { MAT_HALF } else { 0.002 };
        let mat_c = if a == 1 { s.mat[1] } else { 0.0 };
        items.push(square((s.mat[0], mat_c), (MAT_HALF, mat_h), MAT, true));
        items.push(Item::Line(col(states, 3, 3 + a), ORANGE));
        items.push(Item::Line(col(states, 0, a), GRIP));
        items.push(Item::Dots(col(states, 0, a), GRIP));
        let (y, ylab) = if a == 1 {
            ((-0.3, 0.3), "y (m)")
        } else {
            ((-0.05, 0.35), "z (m)")
        };
        panel(area, name, (-0.4, 0.4), y, ("x (m)", ylab), &items)?;
    }
    Ok(())
}

fn block2d(
    root: &DrawingArea<BitMapBackend<'_>, Shift>,
    s: &Block2dScene,
    states: &[Vec<f64>],
) -> Result<(), EnvError> {
    let h = 0.5 * BLOCK;
    let mut items = vec![Item::Rect(
        (-0.1, -0.05),
        (1.6, 0.0),
        RGBColor(200, 185, 160),
        true,
    )];
    if let Some((c, e)) = s.overhang {
        items.push(square((c[0], c[1]), (e[0], e[1]), GRAY, true));
    }
    let colors = [ORANGE, PINK];
    for (i, b) in s.blocks.iter().enumerate() {
        let c = if s.blocks.len() == 1 {
            ORANGE
        } else {
            colors[i % 2]
        };
        items.push(square((b[0], b[1] + h), (h, h), c, false));
        if let Some(last) = states.last().filter(|l| l.len() > 5 + 4 * i) {
            items.push(square((last[4 + 4 * i], last[5 + 4 * i] + h), (h, h), c, true));
        }
        items.push(Item::Line(
            col(states, 4 + 4 * i, 5 + 4 * i)
                .into_iter()
                .map(|(x, y)| (x, y + h))
                .collect(),
            c,
        ));
    }
    if let Some(g) = s.goal {
        items.push(square((g[0], g[1] + h), (h, h), MAT, false));
    }
    if let Some(first) = states.first() {
        let gi = s.grasp_index();
        let grip_box = |st: &Vec<f64>| {
            (
                (st[0] - GRIPPER[0], st[1]),
                (st[0] + GRIPPER[0], st[1] + GRIPPER[1]),
            )
        };
        let (a, b) = grip_box(first);
        items.push(Item::Rect(a, b, GRIP, false));
        items.push(Item::Line(col(states, 0, 1), GRIP));
        let held: Vec<(f64, f64)> = states
            .iter()
            .filter(|st| st.len() > gi && st[gi] >= 0.5)
            .map(|st| (st[0], st[1]))
            .collect();
        items.push(Item::Dots(col(states, 0, 1), GRIP));
        items.push(Item::Dots(held, RED));
    }
    panel(
        root,
        "side view (red: grasping)",
        (-0.1, 1.6),
        (-0.05, 0.6),
        ("x (m)", "y (m)"),
        &items,
    )
}
