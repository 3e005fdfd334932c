//! The figures `reproduce` writes: learned constraints (the paper's figure
//! 4), success per condition (figure 5) and one executed Pick+Push plan
//! (figure 6, drawn by the simulator's renderer).
use std::path::Path;

use plotters::prelude::*;

use super::{ExperimentError, Results};
use crate::learn::ModeModel;

fn err<E: std::fmt::Display>(e: E) -> ExperimentError {
    ExperimentError::Invalid(format!("figure: {e}"))
}

/// A sparse basis of the row space of `w` (reduced row echelon form with
/// full pivoting), each row scaled so that its largest entry is 1 in size:
/// the same constraints, shown the way the paper's figure 4 shows them.
pub fn sparse_basis(w: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let mut a: Vec<Vec<f64>> = w.to_vec();
    let n = a.first().map_or(0, |r| r.len());
    let mut used = vec![false; n];
    for r in 0..a.len() {
        // Pivot: the largest entry among unused columns of rows r..
        let mut best = (0.0, r, 0);
        for (i, row) in a.iter().enumerate().skip(r) {
            for (j, &v) in row.iter().enumerate() {
                if !used[j] && v.abs() > best.0 {
                    best = (v.abs(), i, j);
                }
            }
        }
        if best.0 < 1e-12 {
            break;
        }
        let (_, i, j) = best;
        a.swap(r, i);
        used[j] = true;
        let p = a[r][j];
        a[r].iter_mut().for_each(|v| *v /= p);
        for q in 0..a.len() {
            if q != r {
                let f = a[q][j];
                if f != 0.0 {
                    let pivot_row = a[r].clone();
                    a[q].iter_mut().zip(&pivot_row).for_each(|(v, pv)| *v -= f * pv);
                }
            }
        }
    }
    for row in &mut a {
        for v in row.iter_mut() {
            if v.abs() < 1e-9 {
                *v = 0.0;
            }
        }
        let m = row.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if m > 0.0 {
            row.iter_mut().for_each(|v| *v /= m);
        }
    }
    a
}

/// Figure 4: the learned constraints of each mode of `model` on a feature
/// grid (blue positive, red negative, shown on a sparse basis).
pub fn constraints_png(model: &ModeModel, path: &Path, title: &str) -> Result<(), ExperimentError> {
    crate::plot::register_font();
    let k = model.k();
    let rows: Vec<(String, Vec<f64>)> = model
        .modes
        .iter()
        .flat_map(|m| {
            sparse_basis(&m.w)
                .into_iter()
                .enumerate()
                .map(move |(c, r)| (format!("{} #{c}", m.name), r))
        })
        .collect();
    let cell = 44;
    let (w, h) = ((170 + 2 * k * cell) as u32, (120 + rows.len() * cell + 60) as u32);
    let root = BitMapBackend::new(path, (w, h)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    root.draw(&Text::new(title.to_string(), (10, 10), ("sans-serif", 22)))
        .map_err(err)?;
    let x0 = 160i32;
    let y0 = 90i32;
    for (j, name) in model.features.iter().chain(model.features.iter()).enumerate() {
        let label = if j < k {
            format!("{name}(t)")
        } else {
            format!("{name}(t+1)")
        };
        let x = x0 + (j * cell) as i32 + 4;
        root.draw(&Text::new(
            label,
            (x, y0 - 12),
            ("sans-serif", 11).into_font().transform(FontTransform::Rotate270),
        ))
        .map_err(err)?;
    }
    for (r, (name, row)) in rows.iter().enumerate() {
        let y = y0 + (r * cell) as i32;
        root.draw(&Text::new(
            name.clone(),
            (8, y + cell as i32 / 3),
            ("sans-serif", 14),
        ))
        .map_err(err)?;
        for (j, &v) in row.iter().enumerate() {
            let x = x0 + (j * cell) as i32;
            let s = v.abs().min(1.0);
            let c = if v >= 0.0 {
                RGBColor((255.0 * (1.0 - s)) as u8, (255.0 * (1.0 - 0.6 * s)) as u8, 255)
            } else {
                RGBColor(
                    255,
                    (255.0 * (1.0 - 0.8 * s)) as u8,
                    (255.0 * (1.0 - 0.8 * s)) as u8,
                )
            };
            root.draw(&Rectangle::new(
                [(x, y), (x + cell as i32 - 2, y + cell as i32 - 2)],
                c.filled(),
            ))
            .map_err(err)?;
        }
    }
    root.present().map_err(err)?;
    Ok(())
}

/// Figure 5: success per condition with the bootstrapped 95% intervals
/// (the undisturbed conditions: those without a `loop`).
pub fn success_png(results: &Results, path: &Path) -> Result<(), ExperimentError> {
    crate::plot::register_font();
    let root = BitMapBackend::new(path, (900, 480)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let conditions: Vec<&super::ConditionResult> =
        results.conditions.iter().filter(|c| c.r#loop.is_none()).collect();
    let n = conditions.len();
    let labels: Vec<String> = conditions
        .iter()
        .map(|c| match c.goals {
            Some(g) => format!("reach x{g}"),
            None => c.task.clone(),
        })
        .collect();
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "Success on the test tasks (executed in simulation)",
            ("sans-serif", 22),
        )
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(-0.5f64..(n as f64 - 0.5), 0.0f64..1.05)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(n.max(1))
        .x_label_formatter(&|x| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < labels.len() {
                labels[i as usize].clone()
            } else {
                String::new()
            }
        })
        .y_desc("success")
        .draw()
        .map_err(err)?;
    let blue = RGBColor(70, 110, 200);
    chart
        .draw_series(conditions.iter().enumerate().map(|(i, c)| {
            Rectangle::new(
                [(i as f64 - 0.3, 0.0), (i as f64 + 0.3, c.success)],
                blue.filled(),
            )
        }))
        .map_err(err)?;
    chart
        .draw_series(conditions.iter().enumerate().map(|(i, c)| {
            ErrorBar::new_vertical(
                i as f64,
                c.ci95[0],
                c.success,
                c.ci95[1],
                BLACK.stroke_width(2),
                12,
            )
        }))
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

/// One trajectory of a comparison figure: its name, rows and colour.
pub type Series<'a> = (&'a str, &'a [Vec<f64>], RGBColor);

/// A figure of trajectories over time, one panel per feature (`(index,
/// name)`), with marks (`(panel, step, value)`, e.g. goals) and a vertical
/// line at `event` (e.g. the step a disturbance struck).
pub fn trajectories_png(
    title: &str,
    series: &[Series<'_>],
    features: &[(usize, &str)],
    (marks, event): (&[(usize, usize, f64)], Option<usize>),
    path: &Path,
) -> Result<(), ExperimentError> {
    crate::plot::register_font();
    let rows = features.len().max(1);
    let root = BitMapBackend::new(path, (900, 220 * rows as u32 + 40)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let (top, body) = root.split_vertically(40);
    top.titled(title, ("sans-serif", 22)).map_err(err)?;
    let steps = series.iter().map(|s| s.1.len()).max().unwrap_or(1).max(2);
    for (panel, (area, &(f, name))) in body.split_evenly((rows, 1)).iter().zip(features).enumerate() {
        let values = series
            .iter()
            .flat_map(|s| s.1.iter().filter_map(|r| r.get(f).copied()))
            .chain(marks.iter().filter(|m| m.0 == panel).map(|m| m.2));
        let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
        let pad = ((hi - lo) * 0.1).max(1e-3);
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(60)
            .build_cartesian_2d(0f64..(steps - 1) as f64, (lo - pad)..(hi + pad))
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("step")
            .y_desc(name)
            .draw()
            .map_err(err)?;
        if let Some(t) = event {
            chart
                .draw_series(LineSeries::new(
                    [(t as f64, lo - pad), (t as f64, hi + pad)],
                    RGBColor(200, 60, 60).stroke_width(1),
                ))
                .map_err(err)?;
        }
        for &(label, rows, colour) in series {
            let s = chart
                .draw_series(LineSeries::new(
                    rows.iter()
                        .enumerate()
                        .filter_map(|(t, r)| r.get(f).map(|v| (t as f64, *v))),
                    colour.stroke_width(2),
                ))
                .map_err(err)?;
            if panel == 0 {
                s.label(label).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
            }
        }
        chart
            .draw_series(
                marks
                    .iter()
                    .filter(|m| m.0 == panel)
                    .map(|m| Circle::new((m.1 as f64, m.2), 5, RGBColor(200, 60, 60).filled())),
            )
            .map_err(err)?;
        if panel == 0 {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()
                .map_err(err)?;
        }
    }
    root.present().map_err(err)?;
    Ok(())
}
