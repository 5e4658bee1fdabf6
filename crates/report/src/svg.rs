//! Small SVG charts for the HTML report, written by hand: axes with "nice"
//! ticks (1, 2, 5 × 10^k, or decades on a log scale), labelled with their
//! units; bars, lines and points, horizontal bars, and a heat map. Every
//! number is formatted finite (a NaN or infinite value is left out, never
//! written), and every text is escaped.

use std::fmt::Write;

/// Chart size, px.
const W: f64 = 720.0;
const H: f64 = 300.0;
/// Margins: left, right, top, bottom.
const ML: f64 = 78.0;
const MR: f64 = 16.0;
const MT: f64 = 30.0;
const MB: f64 = 48.0;

/// Colours of the series, in order (colour-blind-safe pairs).
pub const COLOURS: [&str; 4] = ["#d55e00", "#0072b2", "#009e73", "#cc79a7"];

/// `text` with XML's special characters escaped.
pub fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Ticks covering [lo, hi]: 1, 2 or 5 × 10^k apart, about `n` of them.
pub fn nice_ticks(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if !(lo.is_finite() && hi.is_finite()) || hi <= lo {
        return vec![lo];
    }
    let raw = (hi - lo) / n.max(1) as f64;
    let e = raw.log10().floor() as i32;
    let mag = 10f64.powi(e);
    let m = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .find(|m| m * mag >= raw)
        .unwrap_or(10.0);
    let step = m * mag;
    // Tick k is k·m·10^e, computed so that 3 × 0.2 is 0.6, not 0.6000000000000001.
    let tick = |k: f64| {
        if e < 0 {
            k * m / 10f64.powi(-e)
        } else {
            k * m * mag
        }
    };
    let first = (lo / step).floor();
    let mut out = Vec::new();
    for k in 0..=1000 {
        let t = tick(first + k as f64);
        if t > hi + step * 1e-9 {
            break;
        }
        if t >= lo - step * 1e-9 {
            out.push(t);
        }
    }
    out
}

/// A tick's label: few digits, exponent form for very small or large values.
pub fn label(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        // Mantissa to 3 decimals, trailing zeros dropped: 1.2e5, 2.5e-4.
        let s = format!("{v:.3e}");
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        let m = m.trim_end_matches('0').trim_end_matches('.');
        format!("{m}e{e}")
    } else {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    }
}

/// One axis: its range (or decades, for a log scale) and its label.
#[derive(Clone, Debug)]
pub struct Axis {
    /// The label, with the unit: "error (mm)".
    pub title: String,
    /// Smallest value shown.
    pub lo: f64,
    /// Largest value shown.
    pub hi: f64,
    /// Logarithmic (values ≤ 0 are left out).
    pub log: bool,
}

impl Axis {
    /// An axis spanning `values` (from 0 when `from_zero`), with a margin.
    pub fn fit(title: &str, values: impl Iterator<Item = f64>, from_zero: bool, log: bool) -> Axis {
        let vals: Vec<f64> = values
            .filter(|v| v.is_finite() && (!log || *v > 0.0))
            .collect();
        let (mut lo, mut hi) = vals
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        if vals.is_empty() {
            (lo, hi) = if log { (1.0, 10.0) } else { (0.0, 1.0) };
        }
        if log {
            lo = 10f64.powf(lo.log10().floor());
            hi = 10f64.powf(hi.log10().ceil());
            if hi <= lo {
                hi = lo * 10.0;
            }
        } else {
            if from_zero {
                lo = lo.min(0.0);
                hi = hi.max(0.0);
            }
            if hi <= lo {
                hi = lo + if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
            }
            let ticks = nice_ticks(lo, hi, 5);
            let step = if ticks.len() > 1 {
                ticks[1] - ticks[0]
            } else {
                hi - lo
            };
            lo = (lo / step).floor() * step;
            hi = (hi / step).ceil() * step;
        }
        Axis {
            title: title.into(),
            lo,
            hi,
            log,
        }
    }

    /// An axis from `lo` to `hi` exactly (pose numbers: 0.5 to n + 0.5).
    pub fn exact(title: &str, lo: f64, hi: f64) -> Axis {
        Axis {
            title: title.into(),
            lo,
            hi: if hi > lo { hi } else { lo + 1.0 },
            log: false,
        }
    }

    /// The fraction (0 at lo, 1 at hi) of `v`, `None` when it cannot be shown.
    fn fraction(&self, v: f64) -> Option<f64> {
        let f = if self.log {
            if v <= 0.0 {
                return None;
            }
            (v.log10() - self.lo.log10()) / (self.hi.log10() - self.lo.log10())
        } else {
            (v - self.lo) / (self.hi - self.lo)
        };
        f.is_finite().then_some(f)
    }

    fn ticks(&self) -> Vec<f64> {
        if self.log {
            let (a, b) = (
                self.lo.log10().round() as i32,
                self.hi.log10().round() as i32,
            );
            // Every decade up to 9 of them, else every other (or more).
            let every = ((b - a) / 9 + 1).max(1);
            (a..=b)
                .step_by(every as usize)
                .map(|e| 10f64.powi(e))
                .collect()
        } else {
            nice_ticks(self.lo, self.hi, 5)
        }
    }
}

/// A chart being drawn: the plot area of a fixed size and its two axes.
pub struct Chart {
    x: Axis,
    y: Axis,
    body: String,
    legend: Vec<(String, String)>,
    title: String,
}

impl Chart {
    /// An empty chart titled `title` over axes `x` and `y`.
    pub fn new(title: &str, x: Axis, y: Axis) -> Chart {
        Chart {
            x,
            y,
            body: String::new(),
            legend: Vec::new(),
            title: title.into(),
        }
    }

    /// Pixel x of value `v` (clamped into the plot area).
    fn px(&self, v: f64) -> Option<f64> {
        self.x
            .fraction(v)
            .map(|f| ML + f.clamp(0.0, 1.0) * (W - ML - MR))
    }

    /// Pixel y of value `v`.
    fn py(&self, v: f64) -> Option<f64> {
        self.y
            .fraction(v)
            .map(|f| H - MB - f.clamp(0.0, 1.0) * (H - MT - MB))
    }

    /// A dashed horizontal line at `y` across the plot, labelled at its
    /// right end (a threshold); `class="threshold"` with its value.
    pub fn hline(&mut self, y: f64, colour: &str, text: &str) {
        let Some(py) = self.py(y) else { return };
        let _ = write!(
            self.body,
            r#"<line class="threshold" data-value="{}" x1="{ML}" x2="{:.1}" y1="{py:.1}" y2="{py:.1}" stroke="{colour}" stroke-width="1.5" stroke-dasharray="6 4"/><text x="{:.1}" y="{:.1}" font-size="11" text-anchor="end" fill="{colour}">{}</text>"#,
            label(y),
            W - MR,
            W - MR - 4.0,
            py - 4.0,
            escape(text)
        );
    }

    /// Adds a legend entry.
    pub fn legend(&mut self, name: &str, colour: &str) {
        self.legend.push((name.into(), colour.into()));
    }

    /// Vertical bars of width `width` (in x units) at (x, y), from the
    /// axis's bottom (or 0) up.
    pub fn bars(&mut self, points: &[(f64, f64)], width: f64, colour: &str) {
        let base = if self.y.log {
            self.y.lo
        } else {
            0f64.max(self.y.lo)
        };
        for &(x, y) in points {
            let (Some(x0), Some(x1), Some(y0), Some(y1)) = (
                self.px(x - width / 2.0),
                self.px(x + width / 2.0),
                self.py(y),
                self.py(base),
            ) else {
                continue;
            };
            let _ = write!(
                self.body,
                r#"<rect x="{x0:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="{colour}"/>"#,
                y0.min(y1),
                (x1 - x0).max(0.5),
                (y1 - y0).abs()
            );
        }
    }

    /// A polyline through `points`, with dots when `dots`.
    pub fn line(&mut self, points: &[(f64, f64)], colour: &str, dots: bool) {
        let pts: Vec<(f64, f64)> = points
            .iter()
            .filter_map(|&(x, y)| Some((self.px(x)?, self.py(y)?)))
            .collect();
        if pts.len() > 1 {
            let path: Vec<String> = pts.iter().map(|(x, y)| format!("{x:.1},{y:.1}")).collect();
            let _ = write!(
                self.body,
                r#"<polyline fill="none" stroke="{colour}" stroke-width="1.8" points="{}"/>"#,
                path.join(" ")
            );
        }
        if dots || pts.len() == 1 {
            for (x, y) in &pts {
                let _ = write!(
                    self.body,
                    r#"<circle cx="{x:.1}" cy="{y:.1}" r="3" fill="{colour}"/>"#
                );
            }
        }
    }

    /// Small open triangles above (x, y): marks (down-weighted poses).
    pub fn marks(&mut self, points: &[(f64, f64)], colour: &str) {
        for &(x, y) in points {
            let (Some(x), Some(y)) = (self.px(x), self.py(y)) else {
                continue;
            };
            let y = y - 6.0;
            let _ = write!(
                self.body,
                r#"<path d="M{:.1},{:.1} L{:.1},{:.1} L{:.1},{:.1} Z" fill="none" stroke="{colour}" stroke-width="1.5"/>"#,
                x - 4.0,
                y - 7.0,
                x + 4.0,
                y - 7.0,
                x,
                y
            );
        }
    }

    /// The SVG element.
    pub fn render(&self) -> String {
        let mut s = String::new();
        let _ = write!(
            s,
            r#"<svg class="chart" viewBox="0 0 {W} {H}" width="{W}" height="{H}" role="img" data-x="{} {}" data-y="{} {}" data-y-scale="{}"><title>{}</title>"#,
            label(self.x.lo),
            label(self.x.hi),
            label(self.y.lo),
            label(self.y.hi),
            if self.y.log { "log" } else { "linear" },
            escape(&self.title)
        );
        let _ = write!(
            s,
            r#"<text x="{ML}" y="18" font-size="13" font-weight="bold">{}</text>"#,
            escape(&self.title)
        );
        // Grid and ticks.
        for t in self.y.ticks() {
            let Some(y) = self.py(t) else { continue };
            let _ = write!(
                s,
                r##"<line x1="{ML}" x2="{:.1}" y1="{y:.1}" y2="{y:.1}" stroke="#e4e4e4"/><text x="{:.1}" y="{:.1}" font-size="11" text-anchor="end">{}</text>"##,
                W - MR,
                ML - 5.0,
                y + 4.0,
                label(t)
            );
        }
        for t in self.x.ticks() {
            let Some(x) = self.px(t) else { continue };
            let _ = write!(
                s,
                r##"<line x1="{x:.1}" x2="{x:.1}" y1="{:.1}" y2="{:.1}" stroke="#999"/><text x="{x:.1}" y="{:.1}" font-size="11" text-anchor="middle">{}</text>"##,
                H - MB,
                H - MB + 4.0,
                H - MB + 16.0,
                label(t)
            );
        }
        let _ = write!(
            s,
            r##"<rect x="{ML}" y="{MT}" width="{:.1}" height="{:.1}" fill="none" stroke="#999"/>"##,
            W - ML - MR,
            H - MT - MB
        );
        s.push_str(&self.body);
        let _ = write!(
            s,
            r#"<text x="{:.1}" y="{:.1}" font-size="12" text-anchor="middle">{}</text>"#,
            ML + (W - ML - MR) / 2.0,
            H - 10.0,
            escape(&self.x.title)
        );
        let _ = write!(
            s,
            r#"<text transform="translate(16 {:.1}) rotate(-90)" font-size="12" text-anchor="middle">{}</text>"#,
            MT + (H - MT - MB) / 2.0,
            escape(&self.y.title)
        );
        let mut lx = W - MR - 8.0;
        for (name, colour) in self.legend.iter().rev() {
            let width = 7.0 * name.chars().count() as f64 + 22.0;
            lx -= width;
            let _ = write!(
                s,
                r#"<rect x="{lx:.1}" y="8" width="12" height="12" fill="{colour}"/><text x="{:.1}" y="18" font-size="12">{}</text>"#,
                lx + 16.0,
                escape(name)
            );
        }
        s.push_str("</svg>");
        s
    }
}

/// Largest |value| of a deviation chart drawn on a linear axis; beyond it
/// the axis is symmetric-logarithmic, so values of ±1 stay readable beside
/// values of ±1000.
pub const SYMLOG_ABOVE: f64 = 20.0;

/// A symmetric-log axis value: sign(v)·log10(1 + |v|).
fn symlog(v: f64) -> f64 {
    v.signum() * v.abs().ln_1p() / std::f64::consts::LN_10
}

/// The value axis of [`hbars`]: linear, or symmetric-logarithmic past
/// ±[`SYMLOG_ABOVE`]; `lo`, `hi` and the ticks' positions in the drawn
/// coordinate ([`BarAxis::at`]).
struct BarAxis {
    log: bool,
    lo: f64,
    hi: f64,
    ticks: Vec<f64>,
}

impl BarAxis {
    /// The axis for values within ±`bound`.
    fn new(title: &str, bound: f64) -> BarAxis {
        if bound > SYMLOG_ABOVE {
            let decades = bound.log10().ceil() as i32;
            let mut ticks = vec![0.0];
            for e in 0..=decades {
                let t = 10f64.powi(e);
                ticks.extend([-t, t]);
            }
            ticks.sort_by(f64::total_cmp);
            let end = symlog(10f64.powi(decades));
            BarAxis {
                log: true,
                lo: -end,
                hi: end,
                ticks,
            }
        } else {
            let axis = Axis::fit(title, [-bound, bound].into_iter(), true, false);
            BarAxis {
                log: false,
                lo: axis.lo,
                hi: axis.hi,
                ticks: nice_ticks(axis.lo, axis.hi, 6),
            }
        }
    }

    /// The drawn coordinate of value `v`.
    fn at(&self, v: f64) -> f64 {
        if self.log {
            symlog(v)
        } else {
            v
        }
    }

    /// The value at drawn coordinate `a`.
    fn value_at(&self, a: f64) -> f64 {
        if self.log {
            a.signum() * (10f64.powf(a.abs()) - 1.0)
        } else {
            a
        }
    }
}

/// The legend of [`hbars`]' two colours: beyond ±`g`, within.
fn guide_legend(s: &mut String, g: f64) {
    let mut lx = W - MR - 8.0;
    for (name, colour) in [
        (format!("beyond ±{}", label(g)), COLOURS[0]),
        (format!("within ±{}", label(g)), COLOURS[1]),
    ]
    .iter()
    .rev()
    {
        lx -= 7.0 * name.chars().count() as f64 + 22.0;
        let _ = write!(
            s,
            r#"<rect class="legend" x="{lx:.1}" y="8" width="12" height="12" fill="{colour}"/><text x="{:.1}" y="18" font-size="12">{}</text>"#,
            lx + 16.0,
            escape(name)
        );
    }
}

/// Horizontal bars of `values` (one a labelled row), from 0, on an axis
/// titled `x_title`; dashed guides at ±`guide` when given, and a legend of
/// the bars' two colours (beyond the guides, within them). Past
/// ±[`SYMLOG_ABOVE`] the axis is symmetric-logarithmic (ticks 0, ±1, ±10,
/// ...), and says so. The `<svg>` carries its range (`data-x`) and scale
/// (`data-x-scale`), the guides `class="guide"` with their values.
pub fn hbars(
    title: &str,
    x_title: &str,
    labels: &[String],
    values: &[f64],
    guide: Option<f64>,
) -> String {
    let n = labels.len().max(1);
    let row = 16.0;
    let left = 170.0;
    let top = 34.0;
    let plot = W - left - MR;
    let height = top + row * n as f64 + 44.0;
    let bound = values
        .iter()
        .filter(|v| v.is_finite())
        .fold(guide.unwrap_or(0.0), |m, v| m.max(v.abs()));
    let axis = BarAxis::new(x_title, bound);
    let px = |v: f64| left + ((axis.at(v) - axis.lo) / (axis.hi - axis.lo)).clamp(0.0, 1.0) * plot;
    let log = axis.log;
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg class="chart" viewBox="0 0 {W} {height:.0}" width="{W}" height="{height:.0}" role="img" data-x="{} {}" data-x-scale="{}"><title>{}</title><text x="10" y="18" font-size="13" font-weight="bold">{}</text>"#,
        label(axis.value_at(axis.lo)),
        label(axis.value_at(axis.hi)),
        if log { "symlog" } else { "linear" },
        escape(title),
        escape(title)
    );
    let bottom = top + row * n as f64;
    for &t in &axis.ticks {
        let x = px(t);
        let _ = write!(
            s,
            r##"<line x1="{x:.1}" x2="{x:.1}" y1="{top:.1}" y2="{bottom:.1}" stroke="#e4e4e4"/><text x="{x:.1}" y="{:.1}" font-size="11" text-anchor="middle">{}</text>"##,
            bottom + 14.0,
            label(t)
        );
    }
    if let Some(g) = guide {
        for v in [-g, g] {
            let x = px(v);
            let _ = write!(
                s,
                r##"<line class="guide" data-value="{}" x1="{x:.1}" x2="{x:.1}" y1="{top:.1}" y2="{bottom:.1}" stroke="#555" stroke-dasharray="4 3"/>"##,
                label(v)
            );
        }
    }
    let zero = px(0.0);
    for (i, (name, &v)) in labels.iter().zip(values).enumerate() {
        let y = top + row * i as f64;
        let _ = write!(
            s,
            r#"<text x="{:.1}" y="{:.1}" font-size="11" text-anchor="end">{}</text>"#,
            left - 4.0,
            y + 12.0,
            escape(name)
        );
        if !v.is_finite() {
            continue;
        }
        let x = px(v);
        let colour = if v.abs() > guide.unwrap_or(f64::INFINITY) {
            COLOURS[0]
        } else {
            COLOURS[1]
        };
        let _ = write!(
            s,
            r#"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="{colour}" data-value="{}"/>"#,
            zero.min(x),
            y + 3.0,
            (x - zero).abs().max(0.5),
            row - 6.0,
            label(v)
        );
    }
    if let Some(g) = guide {
        guide_legend(&mut s, g);
    }
    let _ = write!(
        s,
        r#"<text x="{:.1}" y="{:.1}" font-size="12" text-anchor="middle">{}</text></svg>"#,
        left + plot / 2.0,
        bottom + 32.0,
        escape(&if log {
            format!("{x_title}; symmetric log scale")
        } else {
            x_title.to_string()
        })
    );
    s
}

/// A heat map of `matrix` (values in [−1, 1], e.g. correlations) with the
/// row and column `labels`: blue negative, red positive.
pub fn heat_map(title: &str, labels: &[String], matrix: &[Vec<f64>]) -> String {
    let n = labels.len();
    let cell = (460.0 / n.max(1) as f64).clamp(6.0, 28.0);
    let left = 150.0;
    // Room for the column labels, written upwards.
    let top = 40.0
        + 6.5
            * labels.iter().map(|l| l.chars().count()).max().unwrap_or(0) as f64
            * (cell * 0.8).min(11.0)
            / 11.0;
    let size = (left + cell * n as f64 + 20.0).max(left + 500.0);
    let height = top + cell * n as f64 + 60.0;
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg class="chart" viewBox="0 0 {size:.0} {height:.0}" width="{size:.0}" height="{height:.0}" role="img"><title>{}</title><text x="10" y="18" font-size="13" font-weight="bold">{}</text>"#,
        escape(title),
        escape(title)
    );
    let font = (cell * 0.8).min(11.0);
    for (j, name) in labels.iter().enumerate() {
        let x = left + cell * j as f64 + cell * 0.7;
        let _ = write!(
            s,
            r#"<text transform="translate({x:.1} {:.1}) rotate(-90)" font-size="{font:.1}">{}</text>"#,
            top - 4.0,
            escape(name)
        );
    }
    for (i, row) in matrix.iter().enumerate().take(n) {
        let y = top + cell * i as f64;
        let _ = write!(
            s,
            r#"<text x="{:.1}" y="{:.1}" font-size="{font:.1}" text-anchor="end">{}</text>"#,
            left - 4.0,
            y + cell * 0.75,
            escape(&labels[i])
        );
        for (j, &v) in row.iter().enumerate().take(n) {
            if !v.is_finite() {
                continue;
            }
            let v = v.clamp(-1.0, 1.0);
            // White at 0, to red (+1) or blue (−1).
            let (r, g, b) = if v >= 0.0 {
                (255.0, 255.0 * (1.0 - v), 255.0 * (1.0 - v))
            } else {
                (255.0 * (1.0 + v), 255.0 * (1.0 + v), 255.0)
            };
            let _ = write!(
                s,
                r#"<rect x="{:.1}" y="{y:.1}" width="{cell:.1}" height="{cell:.1}" fill="rgb({:.0},{:.0},{:.0})"><title>{} · {}: {v:.3}</title></rect>"#,
                left + cell * j as f64,
                r,
                g,
                b,
                escape(&labels[i]),
                escape(&labels[j])
            );
        }
    }
    // The colour scale.
    let y = top + cell * n as f64 + 14.0;
    for k in 0..=20 {
        let v = -1.0 + k as f64 / 10.0;
        let (r, g, b) = if v >= 0.0 {
            (255.0, 255.0 * (1.0 - v), 255.0 * (1.0 - v))
        } else {
            (255.0 * (1.0 + v), 255.0 * (1.0 + v), 255.0)
        };
        let _ = write!(
            s,
            r#"<rect x="{:.1}" y="{y:.1}" width="10" height="10" fill="rgb({r:.0},{g:.0},{b:.0})"/>"#,
            left + 10.0 * k as f64
        );
    }
    let _ = write!(
        s,
        r#"<text x="{left:.1}" y="{:.1}" font-size="11">−1</text><text x="{:.1}" y="{:.1}" font-size="11" text-anchor="middle">0</text><text x="{:.1}" y="{:.1}" font-size="11" text-anchor="end">+1 (correlation coefficient, dimensionless)</text></svg>"#,
        y + 24.0,
        left + 105.0,
        y + 24.0,
        left + 210.0 + 260.0,
        y + 24.0
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_cover_the_range() {
        assert_eq!(nice_ticks(0.0, 1.0, 5), [0.0, 0.2, 0.4, 0.6, 0.8, 1.0]);
        assert_eq!(nice_ticks(0.0, 0.3, 3), [0.0, 0.1, 0.2, 0.3]);
        let t = nice_ticks(-3.7, 12.2, 5);
        assert!(
            t.windows(2).all(|w| (w[1] - w[0] - 5.0).abs() < 1e-9),
            "{t:?}"
        );
        assert_eq!(label(0.30000000000000004), "0.3");
        assert_eq!(label(2.5e-7), "2.5e-7");
        assert_eq!(label(120000.0), "1.2e5");
        assert_eq!(label(100000.0), "1e5");
        assert_eq!(label(0.0), "0");
        let a = Axis::fit("e (mm)", [0.013, 4.4].into_iter(), true, false);
        assert!(a.lo <= 0.0 && a.hi >= 4.4);
        let l = Axis::fit("σ", [3e-4, 2e2, 0.0, f64::NAN].into_iter(), false, true);
        assert_eq!((l.lo, l.hi), (1e-4, 1e3));
        assert_eq!(l.ticks(), [1e-4, 1e-3, 1e-2, 1e-1, 1.0, 1e1, 1e2, 1e3]);
    }

    #[test]
    fn charts_are_valid_escaped_and_finite() {
        let x = Axis::fit("pose", [1.0, 10.0].into_iter(), true, false);
        let y = Axis::fit("error <mm>", [0.5, f64::INFINITY].into_iter(), true, false);
        let mut c = Chart::new("a & b", x, y);
        c.bars(&[(1.0, 0.5), (2.0, f64::NAN)], 0.8, COLOURS[0]);
        c.line(&[(1.0, 0.1), (5.0, 0.4)], COLOURS[1], true);
        c.legend("before", COLOURS[0]);
        let s = c.render();
        assert!(s.starts_with("<svg") && s.ends_with("</svg>"));
        assert!(s.contains("a &amp; b") && s.contains("error &lt;mm&gt;"));
        assert!(!s.contains("NaN") && !s.contains("inf"), "{s}");
        assert_eq!(
            s.matches("<rect").count(),
            3,
            "one bar, the frame, the legend"
        );
        let h = heat_map(
            "ρ",
            &["a".into(), "b".into()],
            &[vec![1.0, -0.5], vec![-0.5, 1.0]],
        );
        assert!(h.contains("rgb(255,0,0)") && h.contains("rgb(128,128,255)"));
    }
}
