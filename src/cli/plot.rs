//! A figure of planned motions in the style of the paper's Figs. 3–4.
//!
//! [`plot_plan`] writes one PNG (1200×500): on the left the Cartesian path of the tip in a 3-D view (robot `z` up,
//! equal scale on all axes so the geometry is not distorted, with each path's shadow on the floor for depth),
//! start and goal marked; on the right the reflected mass (kg) over the waypoint index. One colour per series
//! (e.g. one per objective: minimise RM, maximise RM, plain shortest path), with a legend.
//!
//! Text is drawn with `plotters`' `ab_glyph` backend, which needs no system font libraries: the DejaVu Sans font of
//! Debian's `fonts-dejavu-core` is loaded at run time. Without that file the figure is still drawn, only without
//! any text (titles, ticks, legend), rather than failing a planning run over a missing font.

use std::path::Path;
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{register_font, FontStyle};

use rmplan::Error;

/// One planned motion: its tip positions (m, base frame) and the RM at each waypoint (kg). The two slices may
/// differ in length (e.g. a densely sampled tip path beside RM at the waypoints).
#[derive(Clone, Copy, Debug)]
pub struct PlotSeries<'a> {
    pub label: &'a str,
    pub tip_positions: &'a [[f64; 3]],
    pub rm: &'a [f64],
}

const WIDTH: u32 = 1200;
const HEIGHT: u32 = 500;
const FONT_FILE: &str = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
/// The family plotters asks for by default (axis ticks, legends), so registering it covers every text.
pub(crate) const FONT_FAMILY: &str = "sans-serif";

/// Matplotlib's "tab10" colours: distinct, and readable on white.
pub(crate) const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Write the figure to `path` (must end in `.png`). `goal`, if given, is marked in the 3-D view; the start of
/// every series is marked too.
pub fn plot_plan(path: &Path, title: &str, series: &[PlotSeries], goal: Option<[f64; 3]>) -> Result<(), Error> {
    draw_figure(path, title, series, goal, font_available())
}

/// Register DejaVu Sans with plotters once per process; `false` if the font file is missing or unreadable.
pub(crate) fn font_available() -> bool {
    static AVAILABLE: OnceLock<bool> = OnceLock::new();
    *AVAILABLE.get_or_init(|| match std::fs::read(FONT_FILE) {
        // plotters keeps `&'static` font data; the one leaked copy lives as long as the process anyway.
        Ok(bytes) => register_font(FONT_FAMILY, FontStyle::Normal, Box::leak(bytes.into_boxed_slice())).is_ok(),
        Err(_) => false,
    })
}

fn draw_figure(
    path: &Path,
    title: &str,
    series: &[PlotSeries],
    goal: Option<[f64; 3]>,
    text: bool,
) -> Result<(), Error> {
    check_series(path, series, goal)?;
    let io = |e: String| Error::Io { path: path.to_path_buf(), reason: format!("cannot write the figure: {e}") };
    // Fail before drawing, and with the operating system's plain message rather than plotters' nested one.
    std::fs::File::create(path).map_err(|e| io(e.to_string()))?;
    let root = BitMapBackend::new(path, (WIDTH, HEIGHT)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| io(e.to_string()))?;
    let body = if text { root.titled(title, (FONT_FAMILY, 24)).map_err(|e| io(e.to_string()))? } else { root.clone() };
    let (left, right) = body.split_horizontally(WIDTH / 2);
    draw_tip_paths(&left, series, goal, text).map_err(|e| io(e.to_string()))?;
    draw_rm(&right, series, text).map_err(|e| io(e.to_string()))?;
    // The image is only encoded and written here.
    root.present().map_err(|e| io(e.to_string()))
}

fn check_series(path: &Path, series: &[PlotSeries], goal: Option<[f64; 3]>) -> Result<(), Error> {
    let png = path.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("png"));
    if !png {
        return Err(Error::Invalid(format!("the figure file {} must end in .png", path.display())));
    }
    if series.is_empty() {
        return Err(Error::Invalid("nothing to plot: no series given".into()));
    }
    for s in series {
        if s.tip_positions.is_empty() || s.rm.is_empty() {
            return Err(Error::Invalid(format!("series '{}' has no tip positions or no RM values", s.label)));
        }
        let finite = s.tip_positions.iter().flatten().chain(s.rm).all(|v| v.is_finite());
        if !finite {
            return Err(Error::Invalid(format!("series '{}' has a non-finite value", s.label)));
        }
    }
    if goal.is_some_and(|g| g.iter().any(|v| !v.is_finite())) {
        return Err(Error::Invalid("the goal position has a non-finite value".into()));
    }
    Ok(())
}

pub(crate) type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;
pub(crate) type DrawResult = Result<(), DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>>;

/// Robot (x, y, z) → plotters' 3-D (X, Y, Z) = (y, z, x): plotters' Y axis is the vertical one, so robot z is
/// up, and a cyclic permutation keeps the view right-handed (swapping just y and z would mirror the robot).
pub(crate) fn view(p: [f64; 3]) -> (f64, f64, f64) {
    (p[1], p[2], p[0])
}

/// Axis ranges of equal length centred on the data (tip paths and goal), so that the cube shows true proportions.
fn cube_ranges(series: &[PlotSeries], goal: Option<[f64; 3]>) -> [std::ops::Range<f64>; 3] {
    equal_ranges(series.iter().flat_map(|s| s.tip_positions.iter()).chain(goal.iter()))
}

/// Axis ranges of equal length centred on `points`: 10 % margin, and a single point still gets a 10 cm cube.
pub(crate) fn equal_ranges<'a>(points: impl Iterator<Item = &'a [f64; 3]>) -> [std::ops::Range<f64>; 3] {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let span = (0..3).map(|a| hi[a] - lo[a]).fold(0.0, f64::max).max(0.1) * 1.1;
    [0, 1, 2].map(|a| {
        let mid = 0.5 * (lo[a] + hi[a]);
        mid - 0.5 * span..mid + 0.5 * span
    })
}

/// The 3-D chart of tip paths (robot z up, the ranges of `equal_ranges`), with its axes drawn.
pub(crate) type TipChart<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    plotters::coord::ranged3d::Cartesian3d<
        plotters::coord::types::RangedCoordf64,
        plotters::coord::types::RangedCoordf64,
        plotters::coord::types::RangedCoordf64,
    >,
>;

pub(crate) fn tip_chart<'a, 'b>(
    area: &'a Area<'b>,
    [xr, yr, zr]: &[std::ops::Range<f64>; 3],
    caption: &str,
    text: bool,
) -> Result<TipChart<'a, 'b>, DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>> {
    let mut builder = ChartBuilder::on(area);
    builder.margin(20);
    if text {
        builder.caption(caption, (FONT_FAMILY, 18));
    }
    let mut chart = builder.build_cartesian_3d(yr.clone(), zr.clone(), xr.clone())?;
    chart.with_projection(|mut p| {
        p.yaw = 0.7;
        p.pitch = 0.35;
        p.scale = 0.8;
        p.into_matrix()
    });
    let labels = if text { 5 } else { 0 };
    chart
        .configure_axes()
        .light_grid_style(BLACK.mix(0.08))
        .max_light_lines(2)
        .x_labels(labels)
        .y_labels(labels)
        .z_labels(labels)
        .label_style((FONT_FAMILY, 12))
        .x_formatter(&tick)
        .y_formatter(&tick)
        .z_formatter(&tick)
        .draw()?;
    Ok(chart)
}

/// A tick value in metres: rounded to the µm, which also keeps a rounding-error `-0.0` from showing as "-0.0".
pub(crate) fn tick(v: &f64) -> String {
    format!("{}", (v * 1e6).round() / 1e6 + 0.0)
}

fn draw_tip_paths(area: &Area, series: &[PlotSeries], goal: Option<[f64; 3]>, text: bool) -> DrawResult {
    let ranges = cube_ranges(series, goal);
    let [xr, yr, zr] = ranges.clone();
    let floor = zr.start;
    let mut chart = tip_chart(area, &ranges, "tip path [m]", text)?;

    for (k, s) in series.iter().enumerate() {
        let colour = PALETTE[k % PALETTE.len()];
        // The shadow on the floor makes the height of the path readable in a single view.
        chart.draw_series(LineSeries::new(
            s.tip_positions.iter().map(|p| view([p[0], p[1], floor])),
            colour.mix(0.45).stroke_width(1),
        ))?;
        chart.draw_series(LineSeries::new(s.tip_positions.iter().map(|&p| view(p)), colour.stroke_width(2)))?;
    }

    let starts = series.iter().map(|s| Circle::new(view(s.tip_positions[0]), 5, BLACK.filled()));
    let starts = chart.draw_series(starts)?;
    if text {
        starts.label("start").legend(|(x, y)| Circle::new((x + 10, y), 5, BLACK.filled()));
    }
    if let Some(g) = goal {
        let goals = chart.draw_series(std::iter::once(Cross::new(view(g), 7, BLACK.stroke_width(3))))?;
        if text {
            goals.label("goal").legend(|(x, y)| Cross::new((x + 10, y), 6, BLACK.stroke_width(3)));
        }
    }

    if text {
        // plotters' 3-D axes carry no names. With this projection the robot's x ticks run along the floor edge
        // at y = max, its y ticks along the floor edge at x = max and its z ticks up the edge at (x max, y min):
        // put each name beside the middle of its edge, outside the tick labels.
        let style =
            TextStyle::from((FONT_FAMILY, 16).into_font()).color(&BLACK).pos(Pos::new(HPos::Center, VPos::Center));
        let mid = |r: &std::ops::Range<f64>| 0.5 * (r.start + r.end);
        let out = |r: &std::ops::Range<f64>, f: f64| r.end + f * (r.end - r.start);
        let names = [
            ("x", view([mid(&xr), out(&yr, 0.3), zr.start])),
            ("y", view([out(&xr, 0.3), mid(&yr), zr.start])),
            ("z", view([xr.end, yr.start, out(&zr, 0.07)])),
        ];
        chart.draw_series(names.iter().map(|&(name, at)| Text::new(name, at, style.clone())))?;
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

fn draw_rm(area: &Area, series: &[PlotSeries], text: bool) -> DrawResult {
    let last = series.iter().map(|s| s.rm.len() - 1).max().unwrap_or(0).max(1) as i32;
    let top = series.iter().flat_map(|s| s.rm.iter()).cloned().fold(0.0, f64::max);
    // Headroom above the curves for the legend in the upper right corner, one row per labelled series.
    let rows = series.iter().filter(|s| text && !s.label.is_empty()).count().min(6) as f64;
    let top = if top > 0.0 { top * (1.08 + 0.07 * rows) } else { 1.0 };
    let bottom = series.iter().flat_map(|s| s.rm.iter()).cloned().fold(0.0, f64::min);
    let mut builder = ChartBuilder::on(area);
    builder.margin(20);
    if text {
        builder.caption("reflected mass", (FONT_FAMILY, 18)).x_label_area_size(45).y_label_area_size(60);
    }
    let mut chart = builder.build_cartesian_2d(0..last, bottom..top)?;
    let mut mesh = chart.configure_mesh();
    mesh.light_line_style(BLACK.mix(0.05)).bold_line_style(BLACK.mix(0.15));
    if text {
        mesh.x_desc("waypoint")
            .y_desc("RM [kg]")
            .label_style((FONT_FAMILY, 14))
            .axis_desc_style((FONT_FAMILY, 16))
            .x_labels(10)
            .y_labels(8);
    }
    // Without text there are no label areas, so the mesh draws its grid but no tick labels.
    mesh.draw()?;

    for (k, s) in series.iter().enumerate() {
        let colour = PALETTE[k % PALETTE.len()];
        let line = chart.draw_series(LineSeries::new(
            s.rm.iter().enumerate().map(|(i, &m)| (i as i32, m)),
            colour.stroke_width(2),
        ))?;
        if text && !s.label.is_empty() {
            line.label(s.label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2)));
        }
        // Dots show where the RM was evaluated, unless they are so many that they would only thicken the line.
        if s.rm.len() <= 100 {
            chart.draw_series(s.rm.iter().enumerate().map(|(i, &m)| Circle::new((i as i32, m), 2, colour.filled())))?;
        }
    }
    if text && series.iter().any(|s| !s.label.is_empty()) {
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

    /// Tip positions and RM of one synthetic motion.
    type Motion = (Vec<[f64; 3]>, Vec<f64>);

    /// Two arcs from a shared start to a shared goal, one bowing up, one down, with RM curves of different shape.
    fn synthetic() -> [Motion; 2] {
        let n = 48;
        let (start, goal) = ([0.4, -0.3, 0.3], [0.3, 0.4, 0.5]);
        let arc = |bow: f64| -> Vec<[f64; 3]> {
            (0..n)
                .map(|k| {
                    let t = k as f64 / (n - 1) as f64;
                    let lift = bow * (std::f64::consts::PI * t).sin();
                    [0.0, 1.0, 2.0].map(|a| {
                        let a = a as usize;
                        start[a] + t * (goal[a] - start[a]) + if a == 2 { lift } else { 0.3 * lift }
                    })
                })
                .collect()
        };
        let rm = |base: f64, swing: f64| -> Vec<f64> {
            (0..n).map(|k| base + swing * (std::f64::consts::PI * k as f64 / (n - 1) as f64).sin()).collect()
        };
        [(arc(0.25), rm(4.0, -1.5)), (arc(-0.15), rm(4.0, 3.0))]
    }

    fn temp_png(name: &str) -> std::path::PathBuf {
        std::env::temp_dir().join(format!("rmplan-plot-{}-{name}.png", std::process::id()))
    }

    #[test]
    fn plots_two_series_to_a_png() {
        let [(tip_a, rm_a), (tip_b, rm_b)] = synthetic();
        let series = [
            PlotSeries { label: "min RM", tip_positions: &tip_a, rm: &rm_a },
            PlotSeries { label: "max RM", tip_positions: &tip_b, rm: &rm_b },
        ];
        let out = temp_png("two");
        plot_plan(&out, "UR5, direction +x", &series, Some(*tip_a.last().unwrap())).unwrap();
        let bytes = std::fs::read(&out).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        assert!(bytes.len() > 20_000, "only {} bytes", bytes.len());
        std::fs::remove_file(&out).unwrap();
    }

    #[test]
    fn plots_without_a_font() {
        let [(tip_a, rm_a), _] = synthetic();
        let series = [PlotSeries { label: "min RM", tip_positions: &tip_a, rm: &rm_a }];
        let out = temp_png("nofont");
        draw_figure(&out, "no text", &series, None, false).unwrap();
        assert!(std::fs::metadata(&out).unwrap().len() > 5_000);
        std::fs::remove_file(&out).unwrap();
    }

    #[test]
    fn plots_degenerate_series() {
        // A single waypoint and an all-zero RM still give sensible (non-empty) axis ranges.
        let one = [[0.1, 0.2, 0.3]];
        let zero = [0.0];
        let series = [PlotSeries { label: "", tip_positions: &one, rm: &zero }];
        let out = temp_png("degenerate");
        plot_plan(&out, "one point", &series, None).unwrap();
        assert!(std::fs::metadata(&out).unwrap().len() > 5_000);
        std::fs::remove_file(&out).unwrap();
    }

    #[test]
    fn rejects_bad_input_and_unwritable_paths() {
        let [(tip_a, rm_a), _] = synthetic();
        let ok = [PlotSeries { label: "a", tip_positions: &tip_a, rm: &rm_a }];
        assert!(matches!(plot_plan(&temp_png("empty"), "t", &[], None), Err(Error::Invalid(_))));
        let none = [PlotSeries { label: "a", tip_positions: &[], rm: &rm_a }];
        assert!(matches!(plot_plan(&temp_png("none"), "t", &none, None), Err(Error::Invalid(_))));
        let nan = [f64::NAN];
        let bad = [PlotSeries { label: "a", tip_positions: &tip_a, rm: &nan }];
        assert!(matches!(plot_plan(&temp_png("nan"), "t", &bad, None), Err(Error::Invalid(_))));
        assert!(matches!(plot_plan(Path::new("/tmp/figure.svg"), "t", &ok, None), Err(Error::Invalid(_))));
        let missing_dir = Path::new("/nonexistent-rmplan-dir/figure.png");
        match plot_plan(missing_dir, "t", &ok, None) {
            Err(Error::Io { path, reason }) => {
                assert_eq!(path, missing_dir);
                assert!(!reason.contains('\n'), "{reason}");
            }
            other => panic!("expected an Io error, got {other:?}"),
        }
    }
}

/// One line of [`plot_lines`].
#[derive(Clone, Copy, Debug)]
pub struct Curve<'a> {
    pub label: &'a str,
    pub points: &'a [(f64, f64)],
}

/// An x–y line chart with a logarithmic y axis (e.g. a training loss curve) as a PNG of 900×500; every y must be
/// positive.
pub fn plot_lines(path: &Path, title: &str, labels: (&str, &str), series: &[Curve]) -> Result<(), Error> {
    line_chart(path, title, labels, series, true)
}

/// The same chart with a linear y axis from 0 (e.g. speeds over time); every y must be finite and ≥ 0.
pub fn plot_linear(path: &Path, title: &str, labels: (&str, &str), series: &[Curve]) -> Result<(), Error> {
    line_chart(path, title, labels, series, false)
}

fn line_chart(
    path: &Path,
    title: &str,
    (x_label, y_label): (&str, &str),
    series: &[Curve],
    log: bool,
) -> Result<(), Error> {
    let png = path.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("png"));
    if !png {
        return Err(Error::Invalid(format!("the figure file {} must end in .png", path.display())));
    }
    let points = || series.iter().flat_map(|s| s.points.iter());
    let bad = |y: f64| if log { y <= 0.0 } else { y < 0.0 };
    if points().next().is_none() || points().any(|(x, y)| !x.is_finite() || !y.is_finite() || bad(*y)) {
        return Err(Error::Invalid("nothing to plot, or a non-finite or out-of-range value".into()));
    }
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (x, y) in points() {
        (x0, x1, y0, y1) = (x0.min(*x), x1.max(*x), y0.min(*y), y1.max(*y));
    }
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    if !log {
        y0 = 0.0;
        y1 *= 1.25; // room for the legend
    }
    if y1 <= y0 {
        y1 = y0 * 1.1 + 1e-9;
    }
    let text = font_available();
    let io = |e: String| Error::Io { path: path.to_path_buf(), reason: format!("cannot write the figure: {e}") };
    std::fs::File::create(path).map_err(|e| io(e.to_string()))?;
    let root = BitMapBackend::new(path, (900, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| io(e.to_string()))?;
    let draw = |root: &Area| -> DrawResult {
        let mut builder = ChartBuilder::on(root);
        builder.margin(15);
        if text {
            builder.caption(title, (FONT_FAMILY, 22)).x_label_area_size(40).y_label_area_size(70);
        }
        if log {
            let chart = builder.build_cartesian_2d(x0..x1, (y0..y1).log_scale())?;
            draw_lines(chart, text, (x_label, y_label), series, 3)
        } else {
            let chart = builder.build_cartesian_2d(x0..x1, y0..y1)?;
            draw_lines(chart, text, (x_label, y_label), series, 2)
        }
    };
    draw(&root).map_err(|e| io(e.to_string()))?;
    root.present().map_err(|e| io(e.to_string()))
}

/// The mesh, the lines and the legend of a line chart, whatever its y axis (linear or logarithmic).
fn draw_lines<'a, 'b: 'a, Y>(
    mut chart: ChartContext<'a, BitMapBackend<'b>, Cartesian2d<plotters::coord::types::RangedCoordf64, Y>>,
    text: bool,
    (x_label, y_label): (&str, &str),
    series: &[Curve],
    y_digits: usize,
) -> DrawResult
where
    Y: Ranged<ValueType = f64> + plotters::coord::ranged1d::ValueFormatter<f64>,
{
    if text {
        let whole_x = y_digits == 3; // the loss curve's x is a step count
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .x_label_formatter(&|x| if whole_x { format!("{x:.0}") } else { format!("{x:.2}") })
            .y_label_formatter(&|y| format!("{y:.*}", y_digits))
            .draw()?;
    }
    for (i, s) in series.iter().enumerate() {
        let colour = PALETTE[i % PALETTE.len()];
        let line = chart.draw_series(LineSeries::new(s.points.iter().copied(), colour.stroke_width(2)))?;
        if text {
            line.label(s.label).legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour));
        }
    }
    if text {
        chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw()?;
    }
    Ok(())
}
