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

/// Figure 5: success per condition with the bootstrapped 95% intervals.
pub fn success_png(results: &Results, path: &Path) -> Result<(), ExperimentError> {
    crate::plot::register_font();
    let root = BitMapBackend::new(path, (900, 480)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let n = results.conditions.len();
    let labels: Vec<String> = results
        .conditions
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
        .draw_series(results.conditions.iter().enumerate().map(|(i, c)| {
            Rectangle::new(
                [(i as f64 - 0.3, 0.0), (i as f64 + 0.3, c.success)],
                blue.filled(),
            )
        }))
        .map_err(err)?;
    chart
        .draw_series(results.conditions.iter().enumerate().map(|(i, c)| {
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
