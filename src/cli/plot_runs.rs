//! A figure of many runs in the style of the paper's Figs. 3–4: for each group of runs (e.g. a baseline planner
//! and its RM-optimising counterpart), the tip paths of all runs in one 3-D view, and the RM over the waypoints as
//! the mean with a ±2σ band.

use std::path::Path;

use plotters::prelude::*;

use super::plot::{equal_ranges, font_available, tip_chart, view, Area, DrawResult, FONT_FAMILY, PALETTE};
use rmplan::Error;

/// The runs of one method: per run its tip positions and RM per waypoint (all runs the same length).
pub struct RunGroup<'a> {
    pub label: &'a str,
    pub tip_paths: Vec<&'a [[f64; 3]]>,
    pub rm: Vec<&'a [f64]>,
}

const WIDTH: u32 = 1400;
const HEIGHT: u32 = 560;

/// Write the figure to `path` (`.png`): left the tip paths, right RM mean ± 2σ over the waypoints, one colour per
/// group; `goal` is marked.
pub fn plot_runs(path: &Path, title: &str, groups: &[RunGroup], goal: [f64; 3]) -> Result<(), Error> {
    let png = path.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("png"));
    if !png {
        return Err(Error::Invalid(format!("the figure file {} must end in .png", path.display())));
    }
    for g in groups {
        let length = g.rm.first().map_or(0, |r| r.len());
        if g.rm.is_empty() || g.tip_paths.len() != g.rm.len() || g.rm.iter().any(|r| r.len() != length) {
            return Err(Error::Invalid(format!("group '{}' needs runs of equal length with tip paths", g.label)));
        }
        let finite = g.rm.iter().flat_map(|r| r.iter()).chain(g.tip_paths.iter().flat_map(|p| p.iter().flatten()));
        if !finite.clone().all(|v| v.is_finite()) || g.tip_paths.iter().any(|p| p.is_empty()) {
            return Err(Error::Invalid(format!("group '{}' has an empty path or a non-finite value", g.label)));
        }
    }
    if groups.is_empty() {
        return Err(Error::Invalid("nothing to plot: no runs given".into()));
    }
    let text = font_available();
    let io = |e: String| Error::Io { path: path.to_path_buf(), reason: format!("cannot write the figure: {e}") };
    std::fs::File::create(path).map_err(|e| io(e.to_string()))?;
    let root = BitMapBackend::new(path, (WIDTH, HEIGHT)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| io(e.to_string()))?;
    let body = if text { root.titled(title, (FONT_FAMILY, 24)).map_err(|e| io(e.to_string()))? } else { root.clone() };
    let (left, right) = body.split_horizontally(WIDTH / 2);
    draw_paths(&left, groups, goal, text).map_err(|e| io(e.to_string()))?;
    draw_bands(&right, groups, text).map_err(|e| io(e.to_string()))?;
    root.present().map_err(|e| io(e.to_string()))
}

/// Mean and standard deviation of every waypoint over the runs.
fn waypoint_stats(rm: &[&[f64]]) -> Vec<(f64, f64)> {
    let n = rm.len() as f64;
    (0..rm[0].len())
        .map(|i| {
            let mean = rm.iter().map(|r| r[i]).sum::<f64>() / n;
            let var = rm.iter().map(|r| (r[i] - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
            (mean, var.sqrt())
        })
        .collect()
}

fn draw_paths(area: &Area, groups: &[RunGroup], goal: [f64; 3], text: bool) -> DrawResult {
    let points = groups.iter().flat_map(|g| g.tip_paths.iter().flat_map(|p| p.iter())).chain(std::iter::once(&goal));
    let mut chart = tip_chart(area, &equal_ranges(points), "tip paths of all runs [m]", text)?;
    for (k, g) in groups.iter().enumerate() {
        let colour = PALETTE[k % PALETTE.len()];
        // Many runs overlap: thin, translucent lines show where they concentrate.
        for (i, p) in g.tip_paths.iter().enumerate() {
            let line =
                chart.draw_series(LineSeries::new(p.iter().map(|&q| view(q)), colour.mix(0.5).stroke_width(1)))?;
            if text && i == 0 {
                line.label(g.label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2)));
            }
        }
    }
    let start = groups[0].tip_paths[0][0];
    chart.draw_series(std::iter::once(Circle::new(view(start), 5, BLACK.filled())))?;
    chart.draw_series(std::iter::once(Cross::new(view(goal), 7, BLACK.stroke_width(3))))?;
    if text {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK.mix(0.3))
            .label_font((FONT_FAMILY, 14))
            .draw()?;
    }
    Ok(())
}

fn draw_bands(area: &Area, groups: &[RunGroup], text: bool) -> DrawResult {
    let stats: Vec<Vec<(f64, f64)>> = groups.iter().map(|g| waypoint_stats(&g.rm)).collect();
    let last = stats.iter().map(|s| s.len()).max().unwrap_or(2).max(2) as f64 - 1.0;
    let top = stats.iter().flatten().map(|(m, s)| m + 2.0 * s).fold(0.0, f64::max);
    // RM is a mass: the axis starts at 0, and the bands' lower edges (mean − 2σ) are cut there.
    let bottom = 0.0;
    let top = if top > 0.0 { top * (1.1 + 0.07 * groups.len() as f64) } else { 1.0 };
    let mut builder = ChartBuilder::on(area);
    builder.margin(20);
    if text {
        builder
            .caption("reflected mass: mean ± 2σ over the runs", (FONT_FAMILY, 18))
            .x_label_area_size(45)
            .y_label_area_size(60);
    }
    let mut chart = builder.build_cartesian_2d(0.0..last, bottom..top)?;
    let mut mesh = chart.configure_mesh();
    mesh.light_line_style(BLACK.mix(0.05)).bold_line_style(BLACK.mix(0.15));
    if text {
        mesh.x_desc("waypoint")
            .y_desc("RM [kg]")
            .x_label_formatter(&|x| format!("{x:.0}"))
            .label_style((FONT_FAMILY, 14))
            .axis_desc_style((FONT_FAMILY, 16));
    }
    mesh.draw()?;
    for (k, (g, s)) in groups.iter().zip(&stats).enumerate() {
        let colour = PALETTE[k % PALETTE.len()];
        let upper = s.iter().enumerate().map(|(i, (m, d))| (i as f64, m + 2.0 * d));
        let lower: Vec<(f64, f64)> =
            s.iter().enumerate().map(|(i, (m, d))| (i as f64, (m - 2.0 * d).max(bottom))).collect();
        let band: Vec<(f64, f64)> = upper.chain(lower.into_iter().rev()).collect();
        chart.draw_series(std::iter::once(Polygon::new(band, colour.mix(0.2).filled())))?;
        let line = chart.draw_series(LineSeries::new(
            s.iter().enumerate().map(|(i, (m, _))| (i as f64, *m)),
            colour.stroke_width(2),
        ))?;
        if text {
            line.label(format!("{} ({} runs)", g.label, g.rm.len()))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2)));
        }
    }
    if text {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK.mix(0.3))
            .label_font((FONT_FAMILY, 14))
            .draw()?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plots_groups_of_runs_and_rejects_bad_input() {
        let paths: Vec<Vec<[f64; 3]>> =
            (0..5).map(|r| (0..48).map(|i| [0.3 + 0.005 * i as f64, 0.01 * r as f64, 0.2]).collect()).collect();
        let rm: Vec<Vec<f64>> = (0..5).map(|r| (0..48).map(|i| 0.5 + 0.01 * (i + r) as f64).collect()).collect();
        let group = |label| RunGroup {
            label,
            tip_paths: paths.iter().map(|p| p.as_slice()).collect(),
            rm: rm.iter().map(|r| r.as_slice()).collect(),
        };
        let png = std::env::temp_dir().join(format!("rmplan-plot-runs-{}.png", std::process::id()));
        plot_runs(&png, "runs", &[group("a"), group("b")], [0.55, 0.0, 0.2]).unwrap();
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        std::fs::remove_file(&png).unwrap();
        let stats = waypoint_stats(&[&[1.0, 2.0], &[3.0, 2.0]]);
        assert_eq!(stats[0], (2.0, 2f64.sqrt()));
        assert_eq!(stats[1], (2.0, 0.0));
        assert!(plot_runs(&png.with_extension("jpg"), "x", &[group("a")], [0.0; 3]).is_err());
        assert!(plot_runs(&png, "x", &[], [0.0; 3]).is_err());
        let short = [0.5];
        let bad = RunGroup { label: "bad", tip_paths: vec![&paths[0]], rm: vec![&short, &rm[0]] };
        assert!(plot_runs(&png, "x", &[bad], [0.0; 3]).is_err());
    }
}
