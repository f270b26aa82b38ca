//! Figures for papers, drawn on the server with plotters: time series (one chart, or one
//! panel per motor), and paths with equal scales on both axes, as SVG or PNG. Plain data
//! in, bytes out: no web or database types. Text is drawn with the vendored DejaVu Sans
//! (`fonts/`, Bitstream Vera licence) through plotters' ab_glyph support, so neither SVG
//! nor PNG needs fontconfig or system fonts.

pub mod reduce;

use std::ops::Range;
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::FontStyle;

/// The font every figure uses, registered as plotters' `sans-serif`.
static FONT: &[u8] = include_bytes!("fonts/DejaVuSans.ttf");
const FAMILY: &str = "sans-serif";

/// The smallest and largest width and height a figure may be asked for, px.
pub const MIN_WIDTH_PX: u32 = 200;
pub const MIN_HEIGHT_PX: u32 = 150;
pub const MAX_SIDE_PX: u32 = 4000;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Format {
    Svg,
    Png,
}

impl Format {
    pub fn parse(text: &str) -> Option<Format> {
        match text {
            "svg" => Some(Format::Svg),
            "png" => Some(Format::Png),
            _ => None,
        }
    }

    /// 800×500 logical pixels for SVG; 1600×1000 px for PNG (publication size: 2× the
    /// SVG with the same layout, ~13.5 cm wide at 300 dpi).
    pub fn default_size(self) -> Size {
        match self {
            Format::Svg => Size {
                width_px: 800,
                height_px: 500,
            },
            Format::Png => Size {
                width_px: 1600,
                height_px: 1000,
            },
        }
    }

    pub fn content_type(self) -> &'static str {
        match self {
            Format::Svg => "image/svg+xml",
            Format::Png => "image/png",
        }
    }

    pub fn extension(self) -> &'static str {
        match self {
            Format::Svg => "svg",
            Format::Png => "png",
        }
    }
}

/// A figure's size in pixels (logical pixels for SVG).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Size {
    pub width_px: u32,
    pub height_px: u32,
}

/// One labelled line: `xs[k], ys[k]` are a point (non-finite points are skipped).
#[derive(Debug, Clone, Default)]
pub struct Line {
    pub label: String,
    pub xs: Vec<f64>,
    pub ys: Vec<f64>,
}

/// A chart of lines against a common x, e.g. time. Axis labels carry their units
/// (`time [s]`, `current [A]`).
#[derive(Debug, Clone, Default)]
pub struct Figure {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub lines: Vec<Line>,
}

/// One panel of a `PanelFigure`: its own title and lines, e.g. M2 measured and simulated.
#[derive(Debug, Clone, Default)]
pub struct Panel {
    pub title: String,
    pub lines: Vec<Line>,
}

/// Panels side by side (two columns) sharing the x and y ranges and axis labels.
#[derive(Debug, Clone, Default)]
pub struct PanelFigure {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub panels: Vec<Panel>,
}

#[derive(Debug, thiserror::Error)]
#[error("the figure could not be drawn: {0}")]
pub struct PlotError(String);

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for PlotError {
    fn from(e: DrawingAreaErrorKind<E>) -> PlotError {
        PlotError(e.to_string())
    }
}

/// A time-series chart (lines against x, reduced to their per-pixel-column envelope).
pub fn time_figure(fig: &Figure, format: Format, size: Size) -> Result<Vec<u8>, PlotError> {
    render(Kind::Time(fig), format, size)
}

/// One panel per entry of `fig.panels`, two columns, shared ranges.
pub fn panel_figure(fig: &PanelFigure, format: Format, size: Size) -> Result<Vec<u8>, PlotError> {
    render(Kind::Panels(fig), format, size)
}

/// A path in the plane with equal scales: 1 m on x takes as many pixels as 1 m on y.
pub fn xy_figure(fig: &Figure, format: Format, size: Size) -> Result<Vec<u8>, PlotError> {
    render(Kind::Xy(fig), format, size)
}

enum Kind<'a> {
    Time(&'a Figure),
    Panels(&'a PanelFigure),
    Xy(&'a Figure),
}

/// Draws on an SVG or on an RGB bitmap of `size`, white background; the file's bytes.
fn render(kind: Kind<'_>, format: Format, size: Size) -> Result<Vec<u8>, PlotError> {
    fonts()?;
    let st = Style::for_size(size, format);
    let dim = (size.width_px, size.height_px);
    match format {
        Format::Svg => {
            let mut text = String::new();
            {
                let root = SVGBackend::with_string(&mut text, dim).into_drawing_area();
                root.fill(&WHITE)?;
                draw(&root, &st, &kind)?;
                root.present()?;
            }
            Ok(text.into_bytes())
        }
        Format::Png => {
            let mut rgb = vec![0u8; dim.0 as usize * dim.1 as usize * 3];
            {
                let root = BitMapBackend::with_buffer(&mut rgb, dim).into_drawing_area();
                root.fill(&WHITE)?;
                draw(&root, &st, &kind)?;
                root.present()?;
            }
            encode_png(&rgb, size)
        }
    }
}

fn encode_png(rgb: &[u8], size: Size) -> Result<Vec<u8>, PlotError> {
    let fail = |e: png::EncodingError| PlotError(e.to_string());
    let mut out = Vec::with_capacity(rgb.len() / 16);
    let mut encoder = png::Encoder::new(&mut out, size.width_px, size.height_px);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    // Figures are mostly white: the fast deflate is within a few % of the best here.
    encoder.set_compression(png::Compression::Fast);
    let mut writer = encoder.write_header().map_err(fail)?;
    writer.write_image_data(rgb).map_err(fail)?;
    writer.finish().map_err(fail)?;
    Ok(out)
}

type Area<DB> = DrawingArea<DB, Shift>;
type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

fn draw<DB: DrawingBackend>(root: &Area<DB>, st: &Style, kind: &Kind<'_>) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    match kind {
        Kind::Time(fig) => {
            let area = root.titled(&fig.title, st.font(18.0))?;
            let x = range_of(fig.lines.iter().flat_map(|l| l.xs.iter()), 0.0);
            let y = range_of(fig.lines.iter().flat_map(|l| l.ys.iter()), 0.05);
            let labels = (fig.x_label.as_str(), fig.y_label.as_str());
            time_chart(&area, st, None, labels, &fig.lines, x, y)
        }
        Kind::Panels(fig) => {
            let area = root.titled(&fig.title, st.font(18.0))?;
            let lines = || fig.panels.iter().flat_map(|p| p.lines.iter());
            let x = range_of(lines().flat_map(|l| l.xs.iter()), 0.0);
            let y = range_of(lines().flat_map(|l| l.ys.iter()), 0.05);
            let count = fig.panels.len().max(1);
            let columns = if count == 1 { 1 } else { 2 };
            let cells = area.split_evenly((count.div_ceil(columns), columns));
            let labels = (fig.x_label.as_str(), fig.y_label.as_str());
            for (panel, cell) in fig.panels.iter().zip(&cells) {
                let title = Some(panel.title.as_str());
                time_chart(cell, st, title, labels, &panel.lines, x.clone(), y.clone())?;
            }
            Ok(())
        }
        Kind::Xy(fig) => {
            let area = root.titled(&fig.title, st.font(18.0))?;
            let mut chart = xy_chart(&area, st, &fig.lines)?;
            mesh(&mut chart, st, &fig.x_label, &fig.y_label)?;
            let (w, _) = chart.plotting_area().dim_in_pixel();
            let x = chart.x_range();
            // A quarter of a pixel: the thinned path draws as the full one does.
            let step = (x.end - x.start) / f64::from(w.max(1)) / 4.0;
            let reduced: Vec<Vec<(f64, f64)>> = fig
                .lines
                .iter()
                .map(|l| reduce::thin_path(&l.xs, &l.ys, step))
                .collect();
            draw_lines(&mut chart, st, &fig.lines, &reduced, true)?;
            let r = st.px(4.0) as i32;
            for (i, points) in reduced.iter().enumerate() {
                if let Some(&start) = points.first() {
                    chart.draw_series(std::iter::once(Circle::new(start, r, color(i).filled())))?;
                }
            }
            Ok(())
        }
    }
}

/// Label areas and margins of every chart (scaled).
fn builder<'a, 'b, DB: DrawingBackend>(area: &'a Area<DB>, st: &Style) -> ChartBuilder<'a, 'b, DB> {
    let mut b = ChartBuilder::on(area);
    b.margin(st.px(12.0))
        .x_label_area_size(st.px(48.0))
        .y_label_area_size(st.px(68.0));
    b
}

fn time_chart<DB: DrawingBackend>(
    area: &Area<DB>,
    st: &Style,
    caption: Option<&str>,
    (x_label, y_label): (&str, &str),
    lines: &[Line],
    x: Range<f64>,
    y: Range<f64>,
) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    let with_caption = |area| {
        let mut b = builder(area, st);
        if let Some(c) = caption {
            b.caption(c, st.font(15.0));
        }
        b
    };
    // The plotting area's size does not depend on the ranges: probe it, then leave a strip
    // at the top for the legend so that it covers no data.
    let (_, h) = with_caption(area)
        .build_cartesian_2d(0.0..1.0, 0.0..1.0)?
        .plotting_area()
        .dim_in_pixel();
    let free = (f64::from(legend_strip_px(st, lines)) / f64::from(h.max(1))).min(0.45);
    let y = y.start..y.start + (y.end - y.start) / (1.0 - free);
    let mut chart = with_caption(area).build_cartesian_2d(x.clone(), y)?;
    mesh(&mut chart, st, x_label, y_label)?;
    let columns = chart.plotting_area().dim_in_pixel().0 as usize;
    let reduced: Vec<Vec<(f64, f64)>> = lines
        .iter()
        .map(|l| reduce::envelope(&l.xs, &l.ys, x.start, x.end, columns))
        .collect();
    draw_lines(&mut chart, st, lines, &reduced, false)
}

/// The whole-pixel shifts that make a disc of diameter `width` px.
fn pixel_offsets(width: u32) -> Vec<(i32, i32)> {
    let width = width.max(1) as i32;
    let lo = -(width - 1) / 2;
    let hi = lo + width - 1;
    let centre = f64::from(lo + hi) / 2.0;
    let r_sq = (f64::from(width) / 2.0).powi(2);
    let mut out = Vec::new();
    for dx in lo..=hi {
        for dy in lo..=hi {
            if (f64::from(dx) - centre).powi(2) + (f64::from(dy) - centre).powi(2) <= r_sq {
                out.push((dx, dy));
            }
        }
    }
    out
}

/// The height the legend of `lines` takes, px (nothing without labels).
fn legend_strip_px(st: &Style, lines: &[Line]) -> u32 {
    let rows = lines.iter().filter(|l| !l.label.is_empty()).count() as u32;
    if rows == 0 {
        0
    } else {
        rows * st.px(17.0) + st.px(22.0)
    }
}

/// A tick label with as many decimals as the axis' span needs, and no `-0`.
fn tick(v: f64, span: f64) -> String {
    let decimals = (-(span / 8.0).log10()).ceil().clamp(0.0, 6.0) as usize;
    let text = format!("{v:.decimals$}");
    if text
        .trim_start_matches('-')
        .bytes()
        .all(|b| b == b'0' || b == b'.')
    {
        text.trim_start_matches('-').to_string()
    } else {
        text
    }
}

fn mesh<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    st: &Style,
    x_label: &str,
    y_label: &str,
) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    let (x, y) = (chart.x_range(), chart.y_range());
    let (x_span, y_span) = (x.end - x.start, y.end - y.start);
    let x_tick = move |v: &f64| tick(*v, x_span);
    let y_tick = move |v: &f64| tick(*v, y_span);
    chart
        .configure_mesh()
        .x_label_formatter(&x_tick)
        .y_label_formatter(&y_tick)
        .x_desc(x_label)
        .y_desc(y_label)
        .axis_desc_style(st.font(15.0))
        .label_style(st.font(12.0))
        .x_labels(8)
        .y_labels(7)
        .bold_line_style(RGBColor(225, 225, 225).stroke_width(st.px(1.0)))
        .light_line_style(RGBColor(245, 245, 245).stroke_width(st.px(1.0)))
        .axis_style(BLACK.stroke_width(st.px(1.0)))
        .draw()?;
    Ok(())
}

/// The reduced lines with their legend, top right (in the strip the ranges leave free).
/// With `stacked`, earlier lines are drawn wider, so that lines that coincide (a path and
/// its reference, runs on one trajectory) all stay visible.
fn draw_lines<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    st: &Style,
    lines: &[Line],
    reduced: &[Vec<(f64, f64)>],
    stacked: bool,
) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    let sample = st.px(22.0) as i32;
    let (w, h) = chart.plotting_area().dim_in_pixel();
    let (x, y) = (chart.x_range(), chart.y_range());
    let per_px = (
        (x.end - x.start) / f64::from(w.max(1)),
        (y.end - y.start) / f64::from(h.max(1)),
    );
    for (i, (line, points)) in lines.iter().zip(reduced).enumerate() {
        let c = color(i);
        let under = if stacked { lines.len() - 1 - i } else { 0 };
        let width = st.line() + under as u32 * st.px(2.0);
        // plotters' bitmap backend joins wide polylines with unbounded miters: where a line
        // turns back within a pixel column (every min/max envelope does) it draws long
        // spikes. On bitmaps a wide line is drawn as 1 px lines shifted by whole pixels.
        let offsets = if st.bitmap {
            pixel_offsets(width)
        } else {
            vec![(0, 0)]
        };
        let stroke = if st.bitmap { 1 } else { width };
        for &(dx, dy) in offsets.iter().filter(|&&o| o != (0, 0)) {
            let (dx, dy) = (f64::from(dx) * per_px.0, f64::from(dy) * per_px.1);
            let shifted = points.iter().map(|&(x, y)| (x + dx, y + dy));
            chart.draw_series(LineSeries::new(shifted, c.stroke_width(1)))?;
        }
        chart
            .draw_series(LineSeries::new(
                points.iter().copied(),
                c.stroke_width(stroke),
            ))?
            .label(line.label.as_str())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + sample, y)], c.stroke_width(width))
            });
    }
    if lines.iter().any(|l| !l.label.is_empty()) {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .margin(st.px(8.0))
            .legend_area_size(st.px(30.0))
            .label_font(st.font(13.0))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .draw()?;
    }
    Ok(())
}

/// The chart of a path: ranges widened so that a metre has as many pixels on both axes.
fn xy_chart<'a, DB: DrawingBackend>(
    area: &'a Area<DB>,
    st: &Style,
    lines: &[Line],
) -> Result<Chart<'a, DB>, PlotError>
where
    DB::ErrorType: 'static,
{
    // The plotting area's size does not depend on the ranges: probe it first.
    let probe = builder(area, st).build_cartesian_2d(0.0..1.0, 0.0..1.0)?;
    let (w, h) = probe.plotting_area().dim_in_pixel();
    let x = bounds(lines.iter().flat_map(|l| l.xs.iter()));
    let y = bounds(lines.iter().flat_map(|l| l.ys.iter()));
    let (x, y) = equal_aspect(x, y, w, h, legend_strip_px(st, lines));
    Ok(builder(area, st).build_cartesian_2d(x, y)?)
}

/// Ranges around `x` and `y` (with a 5 % margin) whose metres per pixel are the same on a
/// plotting area of `w × h` px, leaving at least `top_px` free above the data (for the
/// legend): the axis with room to spare is widened, x about its centre.
pub fn equal_aspect(
    x: Option<(f64, f64)>,
    y: Option<(f64, f64)>,
    w: u32,
    h: u32,
    top_px: u32,
) -> (Range<f64>, Range<f64>) {
    let (x0, x1) = x.unwrap_or((0.0, 1.0));
    let (y0, y1) = y.unwrap_or((0.0, 1.0));
    let span = (x1 - x0).max(y1 - y0).max(1e-3);
    let pad = 0.05 * span;
    let (dx, dy) = (x1 - x0 + 2.0 * pad, y1 - y0 + 2.0 * pad);
    let top = f64::from(top_px.min(h.saturating_sub(1) / 2));
    let (w, h) = (f64::from(w.max(1)), f64::from(h.max(1)));
    let m_per_px = (dx / w).max(dy / (h - top));
    let free = m_per_px * h - dy;
    let above = (0.5 * free).max(top * m_per_px);
    let below = free - above;
    let half_x = 0.5 * m_per_px * w;
    let cx = 0.5 * (x0 + x1);
    (cx - half_x..cx + half_x, y0 - pad - below..y1 + pad + above)
}

/// Smallest and largest finite value.
fn bounds<'a>(values: impl Iterator<Item = &'a f64>) -> Option<(f64, f64)> {
    values
        .filter(|v| v.is_finite())
        .fold(None, |acc, &v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// The finite values' range, widened by `pad` of its length on each side; a flat or empty
/// series gets a range around its value.
fn range_of<'a>(values: impl Iterator<Item = &'a f64>, pad: f64) -> Range<f64> {
    match bounds(values) {
        None => 0.0..1.0,
        Some((lo, hi)) if hi - lo <= 1e-12 * lo.abs().max(1.0) => {
            let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
            lo - d..hi + d
        }
        Some((lo, hi)) => {
            let p = pad * (hi - lo);
            lo - p..hi + p
        }
    }
}

/// Layout constants at the SVG's 800×500, scaled with the figure.
struct Style {
    scale: f64,
    /// Drawing on a bitmap (PNG), not SVG.
    bitmap: bool,
}

impl Style {
    fn for_size(size: Size, format: Format) -> Style {
        let default = Format::Svg.default_size();
        let scale = (f64::from(size.width_px) / f64::from(default.width_px))
            .min(f64::from(size.height_px) / f64::from(default.height_px))
            .max(0.4);
        Style {
            scale,
            bitmap: format == Format::Png,
        }
    }

    fn px(&self, base: f64) -> u32 {
        (base * self.scale).round().max(1.0) as u32
    }

    fn font(&self, base: f64) -> FontDesc<'static> {
        (FAMILY, base * self.scale).into_font()
    }

    fn line(&self) -> u32 {
        self.px(1.6)
    }
}

/// Tableau's ten colours: distinct in print and for the common colour-vision deficiencies.
const PALETTE: [RGBColor; 10] = [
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

fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

fn fonts() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED
        .get_or_init(|| plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok());
    if ok {
        Ok(())
    } else {
        Err(PlotError("the vendored font does not load".into()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Line {
        // The 1 m square of paper C, and a sideways stretch to make x and y spans differ.
        let (mut xs, mut ys) = (Vec::new(), Vec::new());
        for k in 0..=400 {
            let s = k as f64 / 100.0;
            let (x, y) = match k / 100 {
                0 => (s, 0.0),
                1 => (1.0, s - 1.0),
                2 => (3.0 - s, 1.0),
                _ => (0.0, 4.0 - s),
            };
            xs.push(2.0 * x);
            ys.push(y);
        }
        Line {
            label: "actual".into(),
            xs,
            ys,
        }
    }

    #[test]
    fn equal_aspect_ranges_have_the_same_metres_per_pixel() {
        for (w, h) in [(700, 380), (380, 700), (1400, 760), (500, 500)] {
            let (x, y) = equal_aspect(Some((0.0, 2.0)), Some((0.0, 1.0)), w, h, 40);
            let mx = (x.end - x.start) / f64::from(w);
            let my = (y.end - y.start) / f64::from(h);
            assert!((mx - my).abs() <= 1e-12 * mx, "{w}x{h}: {mx} vs {my}");
            assert!(x.start < 0.0 && x.end > 2.0 && y.start < 0.0 && y.end > 1.0);
            assert!((y.end - 1.0) / my >= 40.0, "the legend strip is kept free");
        }
    }

    #[test]
    fn the_path_chart_maps_a_metre_to_the_same_pixels_on_both_axes() {
        fonts().unwrap();
        for size in [Format::Svg.default_size(), Format::Png.default_size()] {
            let mut text = String::new();
            let root = SVGBackend::with_string(&mut text, (size.width_px, size.height_px))
                .into_drawing_area();
            let st = Style::for_size(size, Format::Svg);
            let area = root.titled("path", st.font(18.0)).unwrap();
            let chart = xy_chart(&area, &st, &[square()]).unwrap();
            // Over 2 m, so that rounding to whole pixels costs at most 1 px in 2 m.
            let origin = chart.backend_coord(&(0.0, 0.0));
            let along_x = chart.backend_coord(&(2.0, 0.0));
            let along_y = chart.backend_coord(&(0.0, 2.0));
            let px_x = along_x.0 - origin.0;
            let px_y = origin.1 - along_y.1; // pixel rows grow downwards
            assert!(px_x > 100, "{px_x}");
            assert!(
                (px_x - px_y).abs() <= 1,
                "2 m is {px_x} px on x, {px_y} px on y"
            );
            assert_eq!(along_x.1, origin.1);
            assert_eq!(along_y.0, origin.0);
        }
    }

    #[test]
    fn svg_and_png_figures_draw_their_labels_with_the_vendored_font() {
        let fig = Figure {
            title: "power".into(),
            x_label: "time [s]".into(),
            y_label: "power [W]".into(),
            lines: vec![Line {
                label: "total input power".into(),
                xs: (0..1000).map(|k| k as f64 * 0.01).collect(),
                ys: (0..1000)
                    .map(|k| (k as f64 * 0.01).sin() * 20.0 + 30.0)
                    .collect(),
            }],
        };
        let svg =
            String::from_utf8(time_figure(&fig, Format::Svg, Format::Svg.default_size()).unwrap())
                .unwrap();
        assert!(svg.starts_with("<svg"));
        for text in ["time [s]", "power [W]", "total input power"] {
            assert!(svg.contains(text), "no `{text}` in the SVG");
        }
        let png = time_figure(&fig, Format::Png, Format::Png.default_size()).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        let decoder = png::Decoder::new(std::io::Cursor::new(&png));
        let mut reader = decoder.read_info().unwrap();
        assert_eq!((reader.info().width, reader.info().height), (1600, 1000));
        let mut pixels = vec![0; reader.output_buffer_size().unwrap()];
        reader.next_frame(&mut pixels).unwrap();
        // Text was rasterised: some pixels are neither white nor a line colour but grey/black.
        assert!(
            pixels
                .chunks(3)
                .any(|p| p[0] < 60 && p[1] < 60 && p[2] < 60)
        );
    }

    #[test]
    fn a_figure_is_byte_identical_when_drawn_twice() {
        let fig = PanelFigure {
            title: "currents".into(),
            x_label: "time [s]".into(),
            y_label: "current [A]".into(),
            panels: (1..=4)
                .map(|m| Panel {
                    title: format!("M{m}"),
                    lines: vec![Line {
                        label: format!("M{m} simulated"),
                        xs: (0..500).map(|k| k as f64).collect(),
                        ys: (0..500).map(|k| (k * m) as f64 % 7.0).collect(),
                    }],
                })
                .collect(),
        };
        let size = Format::Svg.default_size();
        assert_eq!(
            panel_figure(&fig, Format::Svg, size).unwrap(),
            panel_figure(&fig, Format::Svg, size).unwrap()
        );
    }
}
