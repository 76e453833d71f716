//! rmc's pictures, as PNG files: time series (optionally on a log scale, with an envelope),
//! stacked panels (one per joint), latency percentile distributions on the usual `1/(1−p)`
//! axis, and histograms.
//!
//! Pure drawing: callers hand over the numbers; nothing here reads files or knows about robots.
//! Text is rendered with an embedded DejaVu Sans (no system fonts needed), so the pictures look
//! the same on every machine.
use anyhow::{Result, anyhow};
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// Picture size in pixels.
pub const SIZE: (u32, u32) = (1200, 700);

/// Largest number of points drawn per series; longer series are decimated keeping each
/// bucket's minimum and maximum, so that peaks survive.
pub const MAX_POINTS: usize = 4000;

const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// The colour of series `i` (cycles through eight).
pub fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

fn fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The embedded font is valid; a failure here would only mean blank labels.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular());
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold());
    });
}

/// One line of a chart.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// (x, y) points, x increasing.
    pub points: Vec<(f64, f64)>,
    /// Palette index.
    pub color: usize,
    /// Drawn thicker (the envelope, a bound).
    pub bold: bool,
}

impl Series {
    /// A series in palette colour `color`.
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>, color: usize) -> Self {
        Self { label: label.into(), points, color, bold: false }
    }
    /// The same, drawn thicker.
    pub fn bold(mut self) -> Self {
        self.bold = true;
        self
    }
}

/// Scale of the y axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    /// Linear.
    Linear,
    /// Logarithmic (non-positive values are left out).
    Log,
}

/// A chart: axes, labels, series.
#[derive(Debug, Clone)]
pub struct Chart {
    /// Caption above the plot.
    pub title: String,
    /// x-axis label, with its unit.
    pub x_label: String,
    /// y-axis label, with its unit.
    pub y_label: String,
    /// y scale.
    pub y_scale: Scale,
    /// Lines.
    pub series: Vec<Series>,
}

/// Keeps at most about `max` points: the min and max of each of `max / 2` buckets, in order.
pub fn decimate(points: &[(f64, f64)], max: usize) -> Vec<(f64, f64)> {
    if points.len() <= max || max < 4 {
        return points.to_vec();
    }
    let buckets = max / 2;
    let per = points.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(2 * buckets + 1);
    for chunk in points.chunks(per) {
        let (mut lo, mut hi) = (0, 0);
        for (i, p) in chunk.iter().enumerate() {
            if p.1 < chunk[lo].1 {
                lo = i;
            }
            if p.1 > chunk[hi].1 {
                hi = i;
            }
        }
        let (a, b) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        out.push(chunk[a]);
        if b != a {
            out.push(chunk[b]);
        }
    }
    out
}

fn finite_range(values: impl Iterator<Item = f64>, log: bool) -> Option<(f64, f64)> {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for v in values {
        if v.is_finite() && (!log || v > 0.0) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    (lo <= hi).then_some((lo, hi))
}

fn padded(lo: f64, hi: f64, log: bool) -> (f64, f64) {
    if log {
        let (l, h) = (lo.log10().floor(), hi.log10().ceil());
        let h = if h <= l { l + 1.0 } else { h };
        (10f64.powf(l), 10f64.powf(h))
    } else if hi - lo < 1e-300 {
        (lo - 1.0, hi + 1.0)
    } else {
        let pad = 0.05 * (hi - lo);
        (lo - pad, hi + pad)
    }
}

/// Clips the segment `a`–`b` to the box `[x.0, x.1] × [y.0, y.1]` (Liang–Barsky): with
/// `p(t) = a + t (b − a)`, keeps `t ∈ [t₀, t₁] ⊆ [0, 1]` where every coordinate is inside, and
/// returns `(p(t₀), p(t₁))`, or `None` when the segment misses the box.
fn clip_segment(a: (f64, f64), b: (f64, f64), x: (f64, f64), y: (f64, f64)) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    // Each (p, q): the segment is inside the half-plane where t·p ≤ q.
    for (p, q) in [(-dx, a.0 - x.0), (dx, x.1 - a.0), (-dy, a.1 - y.0), (dy, y.1 - a.1)] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else if p < 0.0 {
            t0 = t0.max(q / p);
        } else {
            t1 = t1.min(q / p);
        }
    }
    // The ends inside the box stay bit-exact, so that consecutive segments still join.
    let at = |t: f64| {
        if t == 0.0 {
            a
        } else if t == 1.0 {
            b
        } else {
            (a.0 + t * dx, a.1 + t * dy)
        }
    };
    (t0 <= t1).then(|| (at(t0), at(t1)))
}

/// The parts of the polyline `points` inside the plot area `x × y` (on a log y axis, clipped
/// where it is drawn straight: in log₁₀ y), each part a polyline of its own. Points that are
/// not finite (or not positive on a log axis) break the line. This is what keeps a series that
/// leaves its panel's range from being drawn over the neighbouring panels: plotters maps such
/// points outside the plot area and draws them there.
pub fn clip_to_area(points: &[(f64, f64)], x: (f64, f64), y: (f64, f64), log: bool) -> Vec<Vec<(f64, f64)>> {
    type Map = fn(f64) -> f64;
    let (to, from): (Map, Map) = if log { (f64::log10, |v| 10f64.powf(v)) } else { (|v| v, |v| v) };
    let ok = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite() && (!log || p.1 > 0.0);
    let yb = (to(y.0), to(y.1));
    let mut parts: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut current: Vec<(f64, f64)> = Vec::new();
    let mut flush = |current: &mut Vec<(f64, f64)>| {
        if !current.is_empty() {
            parts.push(std::mem::take(current));
        }
    };
    for w in points.windows(2) {
        let (a, b) = (w[0], w[1]);
        if !(ok(&a) && ok(&b)) {
            flush(&mut current);
            continue;
        }
        match clip_segment((a.0, to(a.1)), (b.0, to(b.1)), x, yb) {
            Some((p, q)) => {
                let (p, q) = ((p.0, from(p.1)), (q.0, from(q.1)));
                if current.last() != Some(&p) {
                    flush(&mut current);
                    current.push(p);
                }
                current.push(q);
            }
            None => flush(&mut current),
        }
    }
    if let [p] = points
        && ok(p)
        && (x.0..=x.1).contains(&p.0)
        && (y.0..=y.1).contains(&p.1)
    {
        current.push(*p);
    }
    flush(&mut current);
    parts
}

fn err<E: std::fmt::Display>(path: &Path) -> impl Fn(E) -> anyhow::Error + '_ {
    move |e| anyhow!("{}: drawing failed: {e}", path.display())
}

/// Draws `c` into `area` over `x × y_box` (`y` is `y_box` as plotters' axis: linear or log);
/// every series is clipped to that box ([`clip_to_area`]).
fn draw_chart<DB, Y>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    c: &Chart,
    x: (f64, f64),
    y_box: (f64, f64),
    y: Y,
) -> Result<(), String>
where
    DB: DrawingBackend,
    Y: AsRangedCoord<Value = f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let mut chart = ChartBuilder::on(area)
        .caption(&c.title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(85)
        .build_cartesian_2d(x.0..x.1, y)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc(&c.x_label)
        .y_desc(&c.y_label)
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| e.to_string())?;
    let log = c.y_scale == Scale::Log;
    for s in &c.series {
        let col = color(s.color);
        let width = if s.bold { 3 } else { 2 };
        let parts = clip_to_area(&decimate(&s.points, MAX_POINTS), x, y_box, log);
        let style = col.stroke_width(width);
        chart
            .draw_series(parts.into_iter().map(|part| PathElement::new(part, style)))
            .map_err(|e| e.to_string())?
            .label(s.label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], col.stroke_width(3)));
    }
    if c.series.len() > 1 || c.series.iter().any(|s| !s.label.is_empty()) {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 15))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

fn chart_ranges(c: &Chart) -> ((f64, f64), (f64, f64)) {
    let log = c.y_scale == Scale::Log;
    let x = finite_range(c.series.iter().flat_map(|s| s.points.iter().map(|p| p.0)), false).unwrap_or((0.0, 1.0));
    let x = if x.1 > x.0 { x } else { (x.0, x.0 + 1.0) };
    let y = finite_range(c.series.iter().flat_map(|s| s.points.iter().map(|p| p.1)), log).unwrap_or((1.0, 10.0));
    (x, padded(y.0, y.1, log))
}

fn draw_into<DB: DrawingBackend>(area: &DrawingArea<DB, plotters::coord::Shift>, c: &Chart) -> Result<(), String> {
    let (x, y) = chart_ranges(c);
    match c.y_scale {
        Scale::Linear => draw_chart(area, c, x, y, y.0..y.1),
        Scale::Log => draw_chart(area, c, x, y, (y.0..y.1).log_scale()),
    }
}

/// Draws one chart into a PNG at `path`.
pub fn chart(path: &Path, c: &Chart) -> Result<()> {
    fonts();
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(err(path))?;
    draw_into(&root, c).map_err(err(path))?;
    root.present().map_err(err(path))?;
    Ok(())
}

/// Draws charts stacked top to bottom (one per joint, say) into one PNG.
pub fn panels(path: &Path, charts: &[Chart]) -> Result<()> {
    fonts();
    let h = (320 * charts.len().max(1)) as u32;
    let root = BitMapBackend::new(path, (SIZE.0, h.max(SIZE.1 / 2))).into_drawing_area();
    root.fill(&WHITE).map_err(err(path))?;
    for (area, c) in root.split_evenly((charts.len().max(1), 1)).iter().zip(charts) {
        draw_into(area, c).map_err(err(path))?;
    }
    root.present().map_err(err(path))?;
    Ok(())
}

/// One latency distribution: (quantile in [0, 1), value) pairs, quantile increasing — what
/// HdrHistogram's percentile output lists.
#[derive(Debug, Clone)]
pub struct Distribution {
    /// Legend text.
    pub label: String,
    /// (quantile, value).
    pub points: Vec<(f64, f64)>,
}

/// The percentile label of `x = 1/(1−p)`: 1 → "0%", 10 → "90%", 100 → "99%", 1000 → "99.9%".
pub fn percentile_label(x: f64) -> String {
    let p = 100.0 * (1.0 - 1.0 / x);
    let digits = (x.log10().round() as i32 - 2).max(0) as usize;
    format!("{p:.digits$}%")
}

/// Draws latency percentile distributions on the usual log axis `x = 1/(1−p)` (so that 90 %,
/// 99 %, 99.9 %… are evenly spaced), values on a log y axis.
pub fn percentiles(path: &Path, title: &str, y_label: &str, dists: &[Distribution]) -> Result<()> {
    fonts();
    let max_x =
        dists.iter().flat_map(|d| d.points.iter().map(|p| 1.0 / (1.0 - p.0.min(0.999_999)))).fold(10.0f64, f64::max);
    let x_hi = 10f64.powf(max_x.log10().ceil());
    let (ylo, yhi) = finite_range(dists.iter().flat_map(|d| d.points.iter().map(|p| p.1)), true).unwrap_or((1.0, 10.0));
    let (ylo, yhi) = padded(ylo, yhi, true);
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(err(path))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(85)
        .build_cartesian_2d((1.0..x_hi).log_scale(), (ylo..yhi).log_scale())
        .map_err(err(path))?;
    chart
        .configure_mesh()
        .x_desc("percentile (axis: 1/(1 − p))")
        .y_desc(y_label)
        .x_label_formatter(&|x| percentile_label(*x))
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(err(path))?;
    for (i, d) in dists.iter().enumerate() {
        let col = color(i);
        // Clipped to the plot area in (log₁₀ x, log₁₀ y), where the lines are straight: a
        // quantile past 99.9999 % lies right of the axis's last decade.
        let pts: Vec<(f64, f64)> = d
            .points
            .iter()
            .filter(|p| p.0 < 1.0 && p.1 > 0.0 && p.1.is_finite())
            .map(|p| ((1.0 / (1.0 - p.0)).log10(), p.1))
            .collect();
        let parts = clip_to_area(&pts, (0.0, x_hi.log10()), (ylo, yhi), true);
        let style = col.stroke_width(2);
        let unlog = |part: Vec<(f64, f64)>| part.into_iter().map(|(x, y)| (10f64.powf(x), y)).collect::<Vec<_>>();
        chart
            .draw_series(parts.into_iter().map(|part| PathElement::new(unlog(part), style)))
            .map_err(err(path))?
            .label(d.label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], col.stroke_width(3)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(err(path))?;
    root.present().map_err(err(path))?;
    Ok(())
}

/// One bar of a histogram: `[lo, hi)` and its count.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bin {
    /// Lower edge.
    pub lo: f64,
    /// Upper edge.
    pub hi: f64,
    /// Samples in the bin.
    pub count: u64,
}

/// Log-spaced bin edges from `lo` to `hi` (both > 0), `per_decade` bins a decade.
pub fn log_edges(lo: f64, hi: f64, per_decade: usize) -> Vec<f64> {
    let (a, b) = (lo.max(1e-300).log10(), hi.max(lo * 1.0001).log10());
    let n = (((b - a) * per_decade as f64).ceil() as usize).max(1);
    (0..=n).map(|i| 10f64.powf(a + (b - a) * i as f64 / n as f64)).collect()
}

/// Draws a histogram (log x axis, count on a log y axis so that the tail shows).
pub fn histogram(path: &Path, title: &str, x_label: &str, bins: &[Bin]) -> Result<()> {
    fonts();
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(err(path))?;
    let lo = bins.iter().map(|b| b.lo).fold(f64::INFINITY, f64::min);
    let hi = bins.iter().map(|b| b.hi).fold(f64::NEG_INFINITY, f64::max);
    let (lo, hi) = if lo.is_finite() && hi > lo && lo > 0.0 { (lo, hi) } else { (1.0, 10.0) };
    let top = bins.iter().map(|b| b.count).max().unwrap_or(1).max(1) as f64;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(85)
        .build_cartesian_2d((lo..hi).log_scale(), (0.5..top * 2.0).log_scale())
        .map_err(err(path))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc("cycles")
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(err(path))?;
    let col = color(0);
    chart
        .draw_series(
            bins.iter()
                .filter(|b| b.count > 0)
                .map(|b| Rectangle::new([(b.lo, 0.5), (b.hi, b.count as f64)], col.mix(0.75).filled())),
        )
        .map_err(err(path))?;
    root.present().map_err(err(path))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_the_extremes_and_bounds_the_size() {
        let pts: Vec<(f64, f64)> = (0..100_000).map(|i| (i as f64, ((i * 7919) % 1000) as f64)).collect();
        let mut pts = pts;
        pts[54_321].1 = 5000.0;
        pts[12_345].1 = -5000.0;
        let d = decimate(&pts, 1000);
        assert!(d.len() <= 1002, "{}", d.len());
        assert!(d.iter().any(|p| p.1 == 5000.0) && d.iter().any(|p| p.1 == -5000.0));
        assert!(d.windows(2).all(|w| w[0].0 < w[1].0), "x stays increasing");
        assert_eq!(decimate(&pts[..10], 1000).len(), 10);
    }

    #[test]
    fn percentile_axis_labels() {
        assert_eq!(percentile_label(1.0), "0%");
        assert_eq!(percentile_label(10.0), "90%");
        assert_eq!(percentile_label(100.0), "99%");
        assert_eq!(percentile_label(1000.0), "99.9%");
        assert_eq!(percentile_label(10000.0), "99.99%");
    }

    #[test]
    fn log_edges_span_the_range() {
        let e = log_edges(1.0, 1000.0, 10);
        assert_eq!(e.len(), 31);
        assert!((e[0] - 1.0).abs() < 1e-12 && (e[30] - 1000.0).abs() < 1e-9);
        assert!(e.windows(2).all(|w| w[1] > w[0]));
    }

    #[test]
    fn segments_are_clipped_to_the_box() {
        let b = ((0.0, 10.0), (-1.0, 1.0));
        assert_eq!(clip_segment((0.0, 0.0), (1.0, 0.5), b.0, b.1), Some(((0.0, 0.0), (1.0, 0.5))));
        assert_eq!(clip_segment((0.0, 0.0), (2.0, 2.0), b.0, b.1), Some(((0.0, 0.0), (1.0, 1.0))));
        assert_eq!(clip_segment((1.0, 5.0), (2.0, 6.0), b.0, b.1), None);
        // Out above, back in: two parts, each ending on the edge.
        let pts = [(0.0, 0.0), (1.0, 3.0), (2.0, 0.0), (3.0, 0.5)];
        let parts = clip_to_area(&pts, b.0, b.1, false);
        assert_eq!(parts.len(), 2, "{parts:?}");
        let close = |got: &[(f64, f64)], want: &[(f64, f64)]| {
            got.len() == want.len() && got.iter().zip(want).all(|(g, w)| (g.0 - w.0).abs() + (g.1 - w.1).abs() < 1e-12)
        };
        assert!(close(&parts[0], &[(0.0, 0.0), (1.0 / 3.0, 1.0)]), "{parts:?}");
        assert!(close(&parts[1], &[(5.0 / 3.0, 1.0), (2.0, 0.0), (3.0, 0.5)]), "{parts:?}");
        // Inside all along: one part, the points themselves.
        let inside: Vec<(f64, f64)> = (0..50).map(|i| (i as f64 * 0.2, (i as f64 * 0.3).sin() * 0.9)).collect();
        assert_eq!(clip_to_area(&inside, b.0, b.1, false), vec![inside.clone()]);
        let pos: Vec<(f64, f64)> = inside.iter().map(|p| (p.0, p.1 + 1.0)).collect();
        assert_eq!(clip_to_area(&pos, b.0, (0.01, 10.0), true).len(), 1, "log: one part");
        // A NaN breaks the line; on a log axis so does a non-positive value.
        assert_eq!(clip_to_area(&[(0.0, 0.0), (1.0, f64::NAN), (2.0, 0.0), (3.0, 0.0)], b.0, b.1, false).len(), 1);
        let log = clip_to_area(&[(0.0, 0.1), (1.0, 1000.0)], b.0, (0.01, 10.0), true);
        assert_eq!(log.len(), 1);
        assert!((log[0][1].0 - 0.5).abs() < 1e-12 && (log[0][1].1 - 10.0).abs() < 1e-9, "{log:?}");
    }

    /// A series far outside its panel's y-range (±12 where the axis shows ±1) leaves no pixel
    /// of its colour outside its panel's plot area.
    #[test]
    fn a_series_outside_its_range_stays_in_its_panel() {
        fonts();
        let (w, h) = (600u32, 600u32);
        let mut buf = vec![255u8; (w * h * 3) as usize];
        let pts: Vec<(f64, f64)> = (0..2000).map(|i| (i as f64 * 1e-2, 12.0 * (i as f64 * 0.05).sin())).collect();
        let c = Chart {
            title: "τ".into(),
            x_label: "t (s)".into(),
            y_label: "N·m".into(),
            y_scale: Scale::Linear,
            series: vec![Series::new("", pts, 1)],
        };
        let bottom_row;
        {
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            let halves = root.split_evenly((2, 1));
            let x = (0.0, 20.0);
            draw_chart(&halves[0], &c, x, (-1.0, 1.0), -1.0..1.0).unwrap();
            draw_chart(&halves[1], &Chart { series: vec![], ..c.clone() }, x, (-1.0, 1.0), -1.0..1.0).unwrap();
            bottom_row = halves[0].get_pixel_range().1.end as u32;
            root.present().unwrap();
        }
        let red = color(1);
        let is_red = |x: u32, y: u32| {
            let i = ((y * w + x) * 3) as usize;
            (buf[i], buf[i + 1], buf[i + 2]) == (red.0, red.1, red.2)
        };
        let red_rows: Vec<u32> = (0..h).filter(|&y| (0..w).any(|x| is_red(x, y))).collect();
        assert!(!red_rows.is_empty(), "the series is drawn");
        assert!(red_rows.iter().all(|&y| y < bottom_row), "red below the top panel: rows {:?}", red_rows.last());
        // And inside the top panel, within its plot area: the caption (22 px + margins) above.
        assert!(red_rows[0] > 30, "red in the caption: row {}", red_rows[0]);
    }

    #[test]
    fn pictures_are_written_as_png() {
        let dir = std::env::temp_dir().join(format!("rmc-plots-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let pts: Vec<(f64, f64)> = (1..2000).map(|i| (i as f64 * 1e-3, (-(i as f64) * 1e-3).exp())).collect();
        let c = Chart {
            title: "‖e(t)‖".into(),
            x_label: "t (s)".into(),
            y_label: "rad".into(),
            y_scale: Scale::Log,
            series: vec![Series::new("e", pts.clone(), 0), Series::new("bound", pts, 1).bold()],
        };
        chart(&dir.join("a.png"), &c).unwrap();
        panels(&dir.join("b.png"), &[c.clone(), Chart { y_scale: Scale::Linear, ..c }]).unwrap();
        let q: Vec<(f64, f64)> = (0..1000).map(|i| (i as f64 / 1000.0, 10.0 + i as f64)).collect();
        percentiles(&dir.join("c.png"), "latency", "µs", &[Distribution { label: "x".into(), points: q }]).unwrap();
        let bins: Vec<Bin> =
            log_edges(1.0, 100.0, 10).windows(2).map(|w| Bin { lo: w[0], hi: w[1], count: 3 }).collect();
        histogram(&dir.join("d.png"), "hist", "µs", &bins).unwrap();
        for f in ["a.png", "b.png", "c.png", "d.png"] {
            let bytes = std::fs::read(dir.join(f)).unwrap();
            assert_eq!(&bytes[1..4], b"PNG", "{f}");
            assert!(bytes.len() > 5000, "{f} has content: {} bytes", bytes.len());
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
