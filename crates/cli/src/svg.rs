//! Minimal SVG figures: line plots (linear or log axes, legend, vertical markers), scatter and
//! heatmaps. Text is SVG text, so no font library is needed to produce a figure.

use std::fmt::Write;

const W: f64 = 760.0;
const H: f64 = 460.0;
const L: f64 = 80.0;
const R: f64 = 170.0;
const T: f64 = 40.0;
const B: f64 = 60.0;
const COLORS: [&str; 8] = [
    "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf",
];

/// One axis: label (with SI unit), log or linear.
#[derive(Debug, Clone)]
pub struct Axis {
    /// Label with unit, e.g. "frequency (Hz)".
    pub label: String,
    /// Logarithmic.
    pub log: bool,
}

/// A named series of points.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend name.
    pub name: String,
    /// Points (x, y); non-finite points are skipped.
    pub points: Vec<(f64, f64)>,
    /// Draw markers instead of a line.
    pub scatter: bool,
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

struct Scale {
    lo: f64,
    hi: f64,
    log: bool,
    a: f64,
    b: f64,
}

impl Scale {
    fn new(vals: impl Iterator<Item = f64>, log: bool, a: f64, b: f64) -> Scale {
        Scale::padded(vals, log, a, b, true)
    }

    fn padded(vals: impl Iterator<Item = f64>, log: bool, a: f64, b: f64, pad: bool) -> Scale {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for v in vals.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
        if !lo.is_finite() {
            (lo, hi) = (if log { 1.0 } else { 0.0 }, if log { 10.0 } else { 1.0 });
        }
        if hi <= lo {
            hi = if log { lo * 10.0 } else { lo + 1.0 };
        }
        if !log && pad {
            let pad = 0.05 * (hi - lo);
            lo -= pad;
            hi += pad;
        }
        Scale { lo, hi, log, a, b }
    }
    fn map(&self, v: f64) -> f64 {
        let t = if self.log {
            (v.ln() - self.lo.ln()) / (self.hi.ln() - self.lo.ln())
        } else {
            (v - self.lo) / (self.hi - self.lo)
        };
        self.a + t * (self.b - self.a)
    }
    fn ticks(&self) -> Vec<f64> {
        if self.log {
            let (e0, e1) = (
                self.lo.log10().floor() as i32,
                self.hi.log10().ceil() as i32,
            );
            let mut t: Vec<f64> = (e0..=e1)
                .map(|e| 10f64.powi(e))
                .filter(|v| *v >= self.lo * 0.999 && *v <= self.hi * 1.001)
                .collect();
            if t.len() < 2 {
                t = vec![self.lo, self.hi];
            }
            t
        } else {
            let span = self.hi - self.lo;
            let raw = span / 6.0;
            let mag = 10f64.powf(raw.log10().floor());
            let step = [1.0, 2.0, 5.0, 10.0]
                .iter()
                .map(|m| m * mag)
                .find(|s| *s >= raw)
                .unwrap_or(mag * 10.0);
            let mut v = (self.lo / step).ceil() * step;
            let mut t = vec![];
            while v <= self.hi + 1e-12 * span {
                t.push(if v.abs() < 1e-12 * span { 0.0 } else { v });
                v += step;
            }
            t
        }
    }
}

fn fmt_tick(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(1e-3..1e5).contains(&a) {
        format!("{v:.0e}")
    } else {
        let s = format!("{v:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

fn frame(out: &mut String, title: &str, sx: &Scale, sy: &Scale, x: &Axis, y: &Axis) {
    let _ = write!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" font-family="DejaVu Sans, Arial, sans-serif" font-size="12"><rect width="100%" height="100%" fill="white"/><text x="{}" y="22" text-anchor="middle" font-size="15">{}</text>"#,
        (L + W - R) / 2.0,
        esc(title)
    );
    for t in sx.ticks() {
        let px = sx.map(t);
        let _ = write!(
            out,
            r##"<line x1="{px:.1}" y1="{T}" x2="{px:.1}" y2="{:.1}" stroke="#e5e5e5"/><text x="{px:.1}" y="{:.1}" text-anchor="middle">{}</text>"##,
            H - B,
            H - B + 16.0,
            fmt_tick(t)
        );
    }
    for t in sy.ticks() {
        let py = sy.map(t);
        let _ = write!(
            out,
            r##"<line x1="{L}" y1="{py:.1}" x2="{:.1}" y2="{py:.1}" stroke="#e5e5e5"/><text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"##,
            W - R,
            L - 6.0,
            py + 4.0,
            fmt_tick(t)
        );
    }
    let _ = write!(
        out,
        r#"<rect x="{L}" y="{T}" width="{:.1}" height="{:.1}" fill="none" stroke="black"/><text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text><text transform="translate(18,{:.1}) rotate(-90)" text-anchor="middle">{}</text>"#,
        W - R - L,
        H - B - T,
        (L + W - R) / 2.0,
        H - 18.0,
        esc(&x.label),
        (T + H - B) / 2.0,
        esc(&y.label)
    );
}

/// A line or scatter plot with optional vertical markers (frequency, label).
pub fn line_plot(
    title: &str,
    x: &Axis,
    y: &Axis,
    series: &[Series],
    markers: &[(f64, String)],
) -> String {
    let sx = Scale::new(
        series.iter().flat_map(|s| s.points.iter().map(|p| p.0)),
        x.log,
        L,
        W - R,
    );
    let sy = Scale::new(
        series.iter().flat_map(|s| s.points.iter().map(|p| p.1)),
        y.log,
        H - B,
        T,
    );
    let mut out = String::new();
    frame(&mut out, title, &sx, &sy, x, y);
    let ok = |p: &(f64, f64)| {
        p.0.is_finite() && p.1.is_finite() && (!x.log || p.0 > 0.0) && (!y.log || p.1 > 0.0)
    };
    for (k, s) in series.iter().enumerate() {
        let c = COLORS[k % COLORS.len()];
        if s.scatter {
            for p in s.points.iter().filter(|p| ok(p)) {
                let _ = write!(
                    out,
                    r#"<circle cx="{:.1}" cy="{:.1}" r="2.2" fill="{c}" fill-opacity="0.7"/>"#,
                    sx.map(p.0),
                    sy.map(p.1)
                );
            }
        } else {
            let pts: Vec<String> = s
                .points
                .iter()
                .filter(|p| ok(p))
                .map(|p| format!("{:.1},{:.1}", sx.map(p.0), sy.map(p.1)))
                .collect();
            let _ = write!(
                out,
                r#"<polyline fill="none" stroke="{c}" stroke-width="1.6" points="{}"/>"#,
                pts.join(" ")
            );
        }
        let ly = T + 14.0 + 18.0 * k as f64;
        let _ = write!(
            out,
            r#"<rect x="{:.1}" y="{:.1}" width="14" height="4" fill="{c}"/><text x="{:.1}" y="{:.1}">{}</text>"#,
            W - R + 10.0,
            ly - 4.0,
            W - R + 28.0,
            ly + 1.0,
            esc(&s.name)
        );
    }
    for (f, label) in markers.iter().filter(|m| m.0 >= sx.lo && m.0 <= sx.hi) {
        let px = sx.map(*f);
        let _ = write!(
            out,
            r##"<line x1="{px:.1}" y1="{T}" x2="{px:.1}" y2="{:.1}" stroke="#555" stroke-dasharray="4 3"/><text x="{:.1}" y="{:.1}" font-size="10">{}</text>"##,
            H - B,
            px + 3.0,
            T + 12.0,
            esc(label)
        );
    }
    out.push_str("</svg>\n");
    out
}

fn color(t: f64) -> String {
    // A perceptual blue–yellow ramp (viridis end points and middle).
    let stops = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = t.clamp(0.0, 1.0) * (stops.len() - 1) as f64;
    let i = (t.floor() as usize).min(stops.len() - 2);
    let f = t - i as f64;
    let (a, b) = (stops[i], stops[i + 1]);
    format!(
        "rgb({:.0},{:.0},{:.0})",
        a.0 + f * (b.0 - a.0),
        a.1 + f * (b.1 - a.1),
        a.2 + f * (b.2 - a.2)
    )
}

/// A heatmap of z over the grid xs × ys (z[iy][ix], NaN left blank), with a colour bar.
pub fn heatmap(
    title: &str,
    x: &Axis,
    y: &Axis,
    z_label: &str,
    xs: &[f64],
    ys: &[f64],
    z: &[Vec<f64>],
) -> String {
    let (ex, ey) = (cell_edges(xs, x.log), cell_edges(ys, y.log));
    let sx = Scale::padded(ex.iter().flat_map(|e| [e.0, e.1]), x.log, L, W - R, false);
    let sy = Scale::padded(ey.iter().flat_map(|e| [e.0, e.1]), y.log, H - B, T, false);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in z.iter().flatten().filter(|v| v.is_finite()) {
        lo = lo.min(*v);
        hi = hi.max(*v);
    }
    if hi <= lo {
        hi = lo + 1.0;
    }
    let mut out = String::new();
    frame(&mut out, title, &sx, &sy, x, y);
    for (iy, row) in z.iter().enumerate() {
        for (ix, v) in row.iter().enumerate() {
            if !v.is_finite() {
                continue;
            }
            let (x0, x1) = (sx.map(ex[ix].0), sx.map(ex[ix].1));
            let (y0, y1) = (sy.map(ey[iy].1), sy.map(ey[iy].0));
            let _ = write!(
                out,
                r#"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="{}"><title>{v}</title></rect>"#,
                x0.min(x1),
                y0.min(y1),
                (x1 - x0).abs() + 0.3,
                (y1 - y0).abs() + 0.3,
                color((v - lo) / (hi - lo))
            );
        }
    }
    colour_bar(&mut out, lo, hi, z_label);
    out
}

/// The edges of the cells around the grid values `v` (midpoints, geometric on a log axis; the
/// outer edges mirror the inner ones).
fn cell_edges(v: &[f64], log: bool) -> Vec<(f64, f64)> {
    let n = v.len();
    if n == 1 {
        return vec![if log {
            (v[0] / 1.2, v[0] * 1.2)
        } else {
            (v[0] * 0.9, v[0] * 1.1)
        }];
    }
    let mid = |a: f64, b: f64| if log { (a * b).sqrt() } else { 0.5 * (a + b) };
    let mirror = |end: f64, inner: f64| {
        if log {
            end * end / inner
        } else {
            2.0 * end - inner
        }
    };
    (0..n)
        .map(|i| {
            let lo = if i == 0 {
                mirror(v[0], mid(v[0], v[1]))
            } else {
                mid(v[i - 1], v[i])
            };
            let hi = if i + 1 == n {
                mirror(v[n - 1], mid(v[n - 2], v[n - 1]))
            } else {
                mid(v[i], v[i + 1])
            };
            (lo, hi)
        })
        .collect()
}

/// The colour scale from `lo` to `hi` at the right of a heatmap, with five ticks and a label.
fn colour_bar(out: &mut String, lo: f64, hi: f64, label: &str) {
    let (bx, by, bh) = (W - R + 30.0, T, H - B - T);
    for k in 0..50 {
        let t = k as f64 / 49.0;
        let _ = write!(
            out,
            r#"<rect x="{bx}" y="{:.1}" width="18" height="{:.1}" fill="{}"/>"#,
            by + bh * (1.0 - t) - bh / 50.0,
            bh / 49.0,
            color(t)
        );
    }
    for k in 0..=4 {
        let t = k as f64 / 4.0;
        let _ = write!(
            out,
            r#"<text x="{:.1}" y="{:.1}">{}</text>"#,
            bx + 24.0,
            by + bh * (1.0 - t) + 4.0,
            fmt_tick(lo + t * (hi - lo))
        );
    }
    let _ = writeln!(
        out,
        r#"<text transform="translate({:.1},{:.1}) rotate(-90)" text-anchor="middle">{}</text></svg>"#,
        W - 14.0,
        T + bh / 2.0,
        esc(label)
    );
}

/// The embedded font (DejaVu Sans, see assets/DejaVuSans-LICENSE.txt): PNG figures need no
/// system font library or installed font.
const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// Rasterises one of our SVG figures to PNG at twice its nominal size.
pub fn to_png(svg: &str) -> Result<Vec<u8>, String> {
    use resvg::{tiny_skia, usvg};
    let mut opt = usvg::Options {
        font_family: "DejaVu Sans".into(),
        ..usvg::Options::default()
    };
    opt.fontdb_mut().load_font_data(FONT.to_vec());
    let tree = usvg::Tree::from_str(svg, &opt).map_err(|e| format!("cannot render figure: {e}"))?;
    let size = tree.size().to_int_size();
    let mut pixmap =
        tiny_skia::Pixmap::new(size.width() * 2, size.height() * 2).ok_or("figure has no size")?;
    resvg::render(
        &tree,
        tiny_skia::Transform::from_scale(2.0, 2.0),
        &mut pixmap.as_mut(),
    );
    let png = pixmap
        .encode_png()
        .map_err(|e| format!("cannot encode PNG: {e}"))?;
    Ok(marked(png))
}

/// The PNG with hvrs's `Software` text chunk after its header chunk, so that a later run
/// knows the file as its own figure (and may replace it) rather than a user's picture.
fn marked(mut png: Vec<u8>) -> Vec<u8> {
    // The 8-byte signature, then IHDR: length, type, 13 bytes of data, CRC.
    const AFTER_HEADER: usize = 8 + 4 + 4 + 13 + 4;
    let mark = hvrs_model::files::PNG_MARK;
    if png.len() < AFTER_HEADER || &png[12..16] != b"IHDR" {
        return png;
    }
    let mut chunk = ((mark.len() - 4) as u32).to_be_bytes().to_vec();
    chunk.extend_from_slice(mark);
    chunk.extend_from_slice(&crc32(mark).to_be_bytes());
    png.splice(AFTER_HEADER..AFTER_HEADER, chunk);
    png
}

/// CRC-32 (ISO 3309, the PNG chunk checksum) of `bytes`.
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = !0u32;
    for &b in bytes {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}
