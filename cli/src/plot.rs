//! Small reusable PNG line-plot helper (plotters, pure Rust, bitmap backend).
//!
//! Text is rendered with `ab_glyph` from a TTF font found at run time (Debian package
//! `fonts-dejavu-core`: /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf, or the path in the
//! `GRANULAR_PLOT_FONT` environment variable). Files are written atomically (temp + rename).

use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// One line series.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend label; empty = not in the legend.
    pub label: String,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
    /// RGB colour.
    pub color: (u8, u8, u8),
}

/// Plotting error (one line).
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// No usable font.
    #[error("no TTF font for plot text: tried {0} (install fonts-dejavu-core or set GRANULAR_PLOT_FONT)")]
    NoFont(String),
    /// Nothing finite to plot.
    #[error("plot '{0}' has no finite data")]
    NoData(String),
    /// Drawing failed.
    #[error("plot drawing failed: {0}")]
    Draw(String),
    /// File I/O failed.
    #[error("writing {path}: {err}")]
    Io {
        /// Target path.
        path: String,
        /// Cause.
        err: std::io::Error,
    },
}

/// A distinct colour for series `i`.
pub fn palette(i: usize) -> (u8, u8, u8) {
    const P: [(u8, u8, u8); 8] = [
        (31, 119, 180),
        (214, 39, 40),
        (44, 160, 44),
        (255, 127, 14),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (23, 190, 207),
    ];
    P[i % P.len()]
}

fn font_candidates() -> Vec<PathBuf> {
    let mut v = Vec::new();
    if let Ok(p) = std::env::var("GRANULAR_PLOT_FONT") {
        v.push(PathBuf::from(p));
    }
    v.push("/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf".into());
    v.push("/usr/share/fonts/TTF/DejaVuSans.ttf".into());
    v.push("/usr/share/fonts/dejavu/DejaVuSans.ttf".into());
    v
}

static FONT: OnceLock<Result<(), String>> = OnceLock::new();

fn ensure_font() -> Result<(), PlotError> {
    FONT.get_or_init(|| {
        let cands = font_candidates();
        for c in &cands {
            if let Ok(bytes) = std::fs::read(c) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return Ok(());
                }
            }
        }
        Err(cands
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", "))
    })
    .clone()
    .map_err(PlotError::NoFont)
}

/// The temporary name a plot is written to before it is renamed to `path`.
fn temporary_of(path: &Path) -> PathBuf {
    let fname = path
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{fname}.tmp.png"))
}

/// Encodes an RGB picture as a PNG file (the `png` crate directly: plotters' own encoder pulls in
/// the whole `image` crate, JPEG decoder included, for this one call).
fn write_png(path: &Path, rgb: &[u8], (w, h): (u32, u32)) -> Result<(), PlotError> {
    let io = |err: std::io::Error| PlotError::Io {
        path: path.display().to_string(),
        err,
    };
    let encoding = |e: png::EncodingError| match e {
        png::EncodingError::IoError(err) => io(err),
        other => PlotError::Draw(other.to_string()),
    };
    let file = std::fs::File::create(path).map_err(io)?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(encoding)?;
    writer.write_image_data(rgb).map_err(encoding)?;
    writer.finish().map_err(encoding)
}

/// `result`, with the plot's temporary file removed when it is an error (a full disk must not
/// leave half-written pictures behind) and a drawing error naming the file.
fn cleaned(path: &Path, result: Result<(), PlotError>) -> Result<(), PlotError> {
    if result.is_err() {
        let _ = std::fs::remove_file(temporary_of(path));
    }
    result.map_err(|e| match e {
        PlotError::Draw(m) => PlotError::Draw(format!("{}: {m}", path.display())),
        other => other,
    })
}

/// Write a PNG line plot (1000 x 700 px) of `series` to `path`, atomically.
pub fn line_plot(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<(), PlotError> {
    cleaned(path, draw_line_plot(path, title, x_label, y_label, series))
}

fn draw_line_plot(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<(), PlotError> {
    ensure_font()?;
    let pts = series
        .iter()
        .flat_map(|s| s.points.iter())
        .filter(|p| p.0.is_finite() && p.1.is_finite());
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if !(x0.is_finite() && y0.is_finite()) {
        return Err(PlotError::NoData(title.to_string()));
    }
    let pad = |a: f64, b: f64| {
        let d = if b > a {
            0.05 * (b - a)
        } else {
            0.5 * a.abs().max(1.0)
        };
        (a - d, b + d)
    };
    let (x0, x1) = pad(x0, x1);
    let (y0, y1) = pad(y0, y1);
    let tmp = temporary_of(path);
    let draw = |e: &dyn std::fmt::Display| PlotError::Draw(e.to_string());
    let size = (1000, 700);
    let mut pixels = vec![0u8; 3 * size.0 as usize * size.1 as usize];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| draw(&e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 26))
            .margin(15)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| draw(&e))?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .label_style(("sans-serif", 16))
            .draw()
            .map_err(|e| draw(&e))?;
        let mut any_label = false;
        for s in series {
            let c = RGBColor(s.color.0, s.color.1, s.color.2);
            let line = chart
                .draw_series(LineSeries::new(
                    s.points
                        .iter()
                        .copied()
                        .filter(|p| p.0.is_finite() && p.1.is_finite()),
                    c.stroke_width(2),
                ))
                .map_err(|e| draw(&e))?;
            if !s.label.is_empty() {
                any_label = true;
                line.label(s.label.clone()).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
            }
        }
        if any_label {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 16))
                .draw()
                .map_err(|e| draw(&e))?;
        }
        root.present().map_err(|e| draw(&e))?;
    }
    write_png(&tmp, &pixels, size)?;
    std::fs::rename(&tmp, path).map_err(|err| PlotError::Io {
        path: path.display().to_string(),
        err,
    })
}

/// An RGB colour.
pub type Rgb = (u8, u8, u8);

/// One layer of a [`scene_plot`] (coordinates in metres).
#[derive(Debug, Clone)]
pub enum Layer {
    /// Filled disks (x, y, r [m], colour).
    Disks(Vec<(f64, f64, f64, Rgb)>),
    /// Line segments (x0, y0, x1, y1, width [px], colour).
    Segments(Vec<(f64, f64, f64, f64, u32, Rgb)>),
    /// Arrows (x, y, dx, dy in m, colour); heads a quarter of the length.
    Arrows(Vec<(f64, f64, f64, f64, Rgb)>),
    /// Markers (x, y, radius [px], colour).
    Points(Vec<(f64, f64, u32, Rgb)>),
}

/// Write a PNG picture of the rig's plane with equal scales on both axes (about 1200 px wide):
/// the layers in order over [x0, x1] x [y0, y1], and a legend of (label, colour) entries.
pub fn scene_plot(
    path: &Path,
    title: &str,
    bounds: (f64, f64, f64, f64),
    layers: &[Layer],
    legend: &[(String, (u8, u8, u8))],
) -> Result<(), PlotError> {
    cleaned(path, draw_scene_plot(path, title, bounds, layers, legend))
}

fn draw_scene_plot(
    path: &Path,
    title: &str,
    bounds: (f64, f64, f64, f64),
    layers: &[Layer],
    legend: &[(String, (u8, u8, u8))],
) -> Result<(), PlotError> {
    ensure_font()?;
    let (x0, x1, y0, y1) = bounds;
    if !(x1 > x0 && y1 > y0 && x0.is_finite() && y1.is_finite()) {
        return Err(PlotError::NoData(title.to_string()));
    }
    let plot_w = 1100.0;
    let px_per_m = plot_w / (x1 - x0);
    let plot_h = ((y1 - y0) * px_per_m).clamp(150.0, 1600.0);
    let (w, h) = (plot_w as u32 + 110, plot_h as u32 + 110);
    let tmp = temporary_of(path);
    let draw = |e: &dyn std::fmt::Display| PlotError::Draw(e.to_string());
    let rgb = |c: (u8, u8, u8)| RGBColor(c.0, c.1, c.2);
    let mut pixels = vec![0u8; 3 * w as usize * h as usize];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| draw(&e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| draw(&e))?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x [m]")
            .y_desc("y [m]")
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(|e| draw(&e))?;
        let (pw, ph) = chart.plotting_area().dim_in_pixel();
        let scale = (pw as f64 / (x1 - x0)).min(ph as f64 / (y1 - y0));
        for layer in layers {
            match layer {
                Layer::Disks(d) => {
                    chart
                        .draw_series(d.iter().map(|&(x, y, r, c)| {
                            Circle::new(
                                (x, y),
                                ((r * scale).round() as i32).max(1),
                                rgb(c).filled(),
                            )
                        }))
                        .map_err(|e| draw(&e))?;
                }
                Layer::Segments(s) => {
                    chart
                        .draw_series(s.iter().map(|&(a, b, c, d, wd, col)| {
                            PathElement::new(vec![(a, b), (c, d)], rgb(col).stroke_width(wd.max(1)))
                        }))
                        .map_err(|e| draw(&e))?;
                }
                Layer::Arrows(a) => {
                    let mut lines = Vec::new();
                    for &(x, y, dx, dy, c) in a {
                        let (ex, ey) = (x + dx, y + dy);
                        lines.push(((x, y), (ex, ey), c));
                        for s in [1.0f64, -1.0] {
                            let (ca, sa) = ((0.4f64).cos(), s * (0.4f64).sin());
                            let (hx, hy) = (-0.25 * dx, -0.25 * dy);
                            lines.push((
                                (ex, ey),
                                (ex + ca * hx - sa * hy, ey + sa * hx + ca * hy),
                                c,
                            ));
                        }
                    }
                    chart
                        .draw_series(
                            lines.into_iter().map(|(p, q, c)| {
                                PathElement::new(vec![p, q], rgb(c).stroke_width(1))
                            }),
                        )
                        .map_err(|e| draw(&e))?;
                }
                Layer::Points(p) => {
                    chart
                        .draw_series(
                            p.iter().map(|&(x, y, r, c)| {
                                Circle::new((x, y), r as i32, rgb(c).filled())
                            }),
                        )
                        .map_err(|e| draw(&e))?;
                }
            }
        }
        for (label, c) in legend {
            let c = rgb(*c);
            chart
                .draw_series(std::iter::once(Circle::new((x0, y0), 0, c.filled())))
                .map_err(|e| draw(&e))?
                .label(label.clone())
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], c.filled()));
        }
        if !legend.is_empty() {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .draw()
                .map_err(|e| draw(&e))?;
        }
        root.present().map_err(|e| draw(&e))?;
    }
    write_png(&tmp, &pixels, (w, h))?;
    std::fs::rename(&tmp, path).map_err(|err| PlotError::Io {
        path: path.display().to_string(),
        err,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The PNG written decodes to the drawn picture: its size, a white background, and the
    /// series' colour on the line (a regression test for the encoder, now the `png` crate's).
    #[test]
    fn line_plot_writes_a_png_that_decodes_to_the_picture() {
        let dir = std::env::temp_dir().join(format!("granular-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("line.png");
        let series = [Series {
            label: String::new(),
            points: (0..=100)
                .map(|k| (k as f64, (k as f64 / 10.0).sin()))
                .collect(),
            color: (200, 0, 0),
        }];
        line_plot(&path, "test", "x", "y", &series).unwrap();
        let decoder = png::Decoder::new(std::fs::File::open(&path).unwrap());
        let mut reader = decoder.read_info().unwrap();
        let mut pixels = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut pixels).unwrap();
        assert_eq!((info.width, info.height), (1000, 700));
        assert_eq!(info.color_type, png::ColorType::Rgb);
        assert_eq!(&pixels[..3], &[255, 255, 255], "white background");
        let red = pixels.chunks(3).filter(|p| p == &[200, 0, 0]).count();
        assert!(red > 500, "{red} pixels of the series' colour");
        assert!(!temporary_of(&path).exists(), "temporary left");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
