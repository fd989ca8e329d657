//! The drawing machinery every figure shares: the bundled font, one drawing
//! function rendered to both PNG and SVG, atomic writes, and the house style.
//!
//! Text goes through plotters' `ab_glyph` backend, which only knows fonts
//! registered with [`plotters::style::register_font`]; the crate is built
//! without plotters' `ttf` feature, so no system font (and no fontconfig) is
//! ever looked up. DejaVu Sans is compiled into the binary for that reason.
//! In SVG the text stays text, with `font-family="DejaVu Sans, sans-serif"`,
//! so a viewer without DejaVu still falls back to its own sans-serif. In
//! PNG it is rasterised from the same bundled faces, each glyph once per
//! size ([`super::glyphs`]).

use super::supersample;
use crate::error::{Error, Result};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::{register_font, text_anchor, FontStyle};
use std::ffi::OsString;
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The font family every text element names; also the CSS list written to SVG.
pub(crate) const FAMILY: &str = "DejaVu Sans, sans-serif";

pub(crate) const REGULAR_TTF: &[u8] = include_bytes!("fonts/DejaVuSans.ttf");
pub(crate) const BOLD_TTF: &[u8] = include_bytes!("fonts/DejaVuSans-Bold.ttf");

/// Registers the bundled fonts once per process. Registered under [`FAMILY`]
/// and under plotters' generic `"sans-serif"` too, so that any text style that
/// falls back to plotters' default family still finds a font.
pub(crate) fn ensure_fonts() -> Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        let mut ok = true;
        for name in [FAMILY, "sans-serif"] {
            ok &= register_font(name, FontStyle::Normal, REGULAR_TTF).is_ok();
            ok &= register_font(name, FontStyle::Bold, BOLD_TTF).is_ok();
        }
        ok
    });
    if ok {
        Ok(())
    } else {
        Err(Error::Internal(
            "the bundled DejaVu Sans font could not be parsed".to_string(),
        ))
    }
}

/// What a figure's drawing function returns, for any backend.
pub(crate) type FigResult<DB> =
    std::result::Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// A figure: its pixel size and one drawing function generic over the
/// backend, so that the PNG and the SVG cannot drift apart.
pub(crate) trait Figure {
    /// Width and height in pixels (PNG) or user units (SVG).
    fn size(&self) -> (u32, u32);
    /// Draws the whole figure on `root`.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> FigResult<DB>;
}

/// `stem` with `.ext` appended (not substituted: a stem may contain dots).
pub(crate) fn with_ext(stem: &Path, ext: &str) -> PathBuf {
    let mut s = OsString::from(stem.as_os_str());
    s.push(".");
    s.push(ext);
    PathBuf::from(s)
}

/// A temporary sibling of `target` that keeps `target`'s extension (the PNG
/// encoder picks the format from it), so that a rename can publish it.
fn temp_sibling(target: &Path, ext: &str) -> PathBuf {
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "figure".to_string());
    let tmp = format!(".{name}.tmp{}.{ext}", std::process::id());
    target.with_file_name(tmp)
}

fn draw_error(path: &Path, what: impl std::fmt::Display) -> Error {
    Error::io(
        path,
        std::io::Error::other(format!("drawing the figure failed: {what}")),
    )
}

/// Publishes `tmp` as `target`, removing `tmp` if that fails.
fn publish(tmp: &Path, target: &Path) -> Result<()> {
    fs::rename(tmp, target).map_err(|e| {
        let _ = fs::remove_file(tmp);
        Error::io(target, e)
    })
}

/// Renders `fig` to `<stem>.png` and `<stem>.svg`, each written to a
/// temporary file in the same folder and renamed into place, so a reader never
/// sees half a figure. Creates the folder if needed.
pub(crate) fn render(stem: &Path, fig: &impl Figure) -> Result<()> {
    ensure_fonts()?;
    let size = fig.size();
    let png = with_ext(stem, "png");
    let svg = with_ext(stem, "svg");
    if let Some(dir) = png.parent().filter(|d| !d.as_os_str().is_empty()) {
        // A hidden folder is a report's temporary folder (report::atomic),
        // made before any figure: if it is gone, the run was interrupted and
        // its cleanup removed it, so it must not be made again.
        let hidden = dir
            .file_name()
            .is_some_and(|n| n.to_string_lossy().starts_with('.'));
        if !(hidden && !dir.exists()) {
            fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        }
    }

    let tmp_png = temp_sibling(&png, "png");
    if let Err(e) = render_png(&tmp_png, fig) {
        let _ = fs::remove_file(&tmp_png);
        return Err(draw_error(&png, e));
    }
    publish(&tmp_png, &png)?;

    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
        fig.draw(&root)
            .and_then(|_| root.present())
            .map_err(|e| draw_error(&svg, e))?;
    }
    let tmp_svg = temp_sibling(&svg, "svg");
    fs::write(&tmp_svg, text.as_bytes()).map_err(|e| {
        let _ = fs::remove_file(&tmp_svg);
        Error::io(&svg, e)
    })?;
    publish(&tmp_svg, &svg)
}

/// Draws `fig` anti-aliased ([`supersample`]: at [`supersample::FACTOR`]
/// times the size, averaged down) and encodes it as the PNG `path`.
fn render_png(path: &Path, fig: &impl Figure) -> std::result::Result<(), String> {
    let size = fig.size();
    let small = supersample::with_canvas(size, |big, stale| {
        {
            let backend = if stale {
                supersample::Supersampled::reusing(big, size)
            } else {
                supersample::Supersampled::new(big, size)
            };
            let root = backend.into_drawing_area();
            fig.draw(&root)
                .and_then(|_| root.present())
                .map_err(|e| e.to_string())?;
        }
        Ok::<_, String>(supersample::downsample(big, size))
    })?;
    encode_png(path, &small, size)
}

/// Writes RGB `pixels` of `size` as the PNG `path`, each row filtered by
/// Paeth's predictor (Paeth 1991; PNG specification §9) and compressed
/// by the fast deflate plotters' bitmap backend uses too.
///
/// Why Paeth rather than the adaptive choice among the five filters that
/// plotters and `image` default to: measured on the deep sample's five
/// figures, the adaptive choice took 14.9 ms to encode them and Paeth
/// 8.4 ms, for 598 kB against 617 kB (the track map smaller with Paeth);
/// Sub and Up took 7.3 ms but 1.0 MB.
fn encode_png(path: &Path, pixels: &[u8], size: (u32, u32)) -> std::result::Result<(), String> {
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    use image::ImageEncoder;
    let file = fs::File::create(path).map_err(|e| e.to_string())?;
    let mut out = std::io::BufWriter::new(file);
    PngEncoder::new_with_quality(&mut out, CompressionType::Fast, FilterType::Paeth)
        .write_image(pixels, size.0, size.1, image::ColorType::Rgb8)
        .map_err(|e| e.to_string())?;
    std::io::Write::flush(&mut out).map_err(|e| e.to_string())
}

// ---- house style -------------------------------------------------------

/// A text style in the bundled family.
pub(crate) fn font(size_px: f64) -> TextStyle<'static> {
    (FAMILY, size_px).into_font().color(&BLACK)
}

/// A bold text style in the bundled family.
pub(crate) fn bold(size_px: f64) -> TextStyle<'static> {
    (FAMILY, size_px, FontStyle::Bold).into_font().color(&BLACK)
}

/// Axis tick labels.
pub(crate) const TICK_PX: f64 = 15.0;
/// Axis descriptions.
pub(crate) const DESC_PX: f64 = 18.0;
/// Legend entries.
pub(crate) const LEGEND_PX: f64 = 15.0;
/// Figure title, before shrinking to fit.
pub(crate) const TITLE_PX: f64 = 26.0;
/// Footnotes (skipped values, clipping).
pub(crate) const NOTE_PX: f64 = 14.0;

/// Okabe & Ito (2008) colour-blind-safe palette, in the order series use it.
pub(crate) const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),   // blue
    RGBColor(213, 94, 0),    // vermillion
    RGBColor(0, 158, 115),   // bluish green
    RGBColor(204, 121, 167), // reddish purple
    RGBColor(230, 159, 0),   // orange
    RGBColor(86, 180, 233),  // sky blue
    RGBColor(120, 120, 120), // grey
];

/// The colour of series `i`, cycling through [`PALETTE`].
pub(crate) fn series_colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// Fills the background, draws `title` (shrunk until it fits the width) and
/// `notes` (one footnote line each, at the bottom), and returns the area left
/// for the plot itself.
pub(crate) fn frame<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    notes: &[String],
) -> std::result::Result<DrawingArea<DB, Shift>, DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let (w, _) = root.dim_in_pixel();
    let mut size = TITLE_PX;
    while size > 12.0 {
        let (tw, _) = root.estimate_text_size(title, &bold(size))?;
        if tw + 20 <= w {
            break;
        }
        size -= 1.0;
    }
    let title_h = (size * 1.8) as u32;
    let (top, rest) = root.split_vertically(title_h);
    top.draw_text(
        title,
        &bold(size).pos(text_anchor::Pos::new(
            text_anchor::HPos::Center,
            text_anchor::VPos::Center,
        )),
        (w as i32 / 2, title_h as i32 / 2 + 2),
    )?;
    if notes.is_empty() {
        return Ok(rest);
    }
    let line_h = (NOTE_PX * 1.4) as u32;
    let (_, h) = rest.dim_in_pixel();
    let note_h = line_h * notes.len() as u32 + 6;
    let (body, foot) = rest.split_vertically(h.saturating_sub(note_h));
    for (i, note) in notes.iter().enumerate() {
        foot.draw_text(
            note,
            &font(NOTE_PX).color(&RGBColor(90, 90, 90)),
            (12, 2 + (i as u32 * line_h) as i32),
        )?;
    }
    Ok(body)
}

/// Draws a centred message where a plot would be, for inputs with nothing to
/// draw: the figure file still exists, and says why it is empty.
pub(crate) fn placeholder<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    message: &str,
) -> FigResult<DB> {
    let (w, h) = area.dim_in_pixel();
    area.draw(&Rectangle::new(
        [(20, 10), (w as i32 - 20, h as i32 - 20)],
        ShapeStyle::from(&RGBColor(160, 160, 160)).stroke_width(1),
    ))?;
    area.draw_text(
        message,
        &font(DESC_PX).pos(text_anchor::Pos::new(
            text_anchor::HPos::Center,
            text_anchor::VPos::Center,
        )),
        (w as i32 / 2, h as i32 / 2),
    )
}

/// Formats a length in metres (or any value) with about three significant
/// digits, switching to scientific notation outside 1e-3..1e5.
pub(crate) fn fmt_num(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if a == 0.0 {
        return "0".to_string();
    }
    if !(1e-3..1e5).contains(&a) {
        return format!("{x:.2e}");
    }
    let decimals = (2 - a.log10().floor() as i32).clamp(0, 6) as usize;
    format!("{x:.decimals$}")
}

/// A tick-label formatter for an axis spanning `span`: enough decimals to tell
/// neighbouring ticks (about a tenth of the span) apart, never "-0".
pub(crate) fn tick_formatter(span: f64) -> impl Fn(&f64) -> String {
    let step = (span / 10.0).abs();
    let sci = !(1e-4..1e6).contains(&step) && step > 0.0;
    let decimals = if step > 0.0 && step.is_finite() {
        (-step.log10().floor()).clamp(0.0, 8.0) as usize
    } else {
        2
    };
    move |v: &f64| {
        let v = if v.abs() < step * 1e-6 { 0.0 } else { *v };
        if sci {
            format!("{v:.1e}")
        } else {
            format!("{v:.decimals$}")
        }
    }
}

/// A note for `n` skipped unplottable inputs, or nothing when `n == 0`.
pub(crate) fn skipped_note(n: usize, what: &str) -> Option<String> {
    (n > 0).then(|| {
        format!("{n} non-finite {what} (NaN, infinite or beyond ±1e150) skipped, not plotted")
    })
}

/// What a legend entry shows next to its text.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Key {
    /// A line segment: colour, width, dashed?
    Line(RGBColor, u32, bool),
    /// A filled dot with a dark outline.
    Dot(RGBColor),
    /// A diagonal cross (rejected pings).
    Cross(RGBColor),
    /// An upright plus (the target).
    Plus(RGBColor),
}

/// Draws a boxed legend with its top-left corner at `(x, y)` of `area`, for
/// legends that must sit beside a chart rather than over its data (plotters
/// clips its own legends to the plotting area). Returns the box height.
pub(crate) fn legend_box<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (x, y): (i32, i32),
    entries: &[(String, Key)],
) -> std::result::Result<i32, DrawingAreaErrorKind<DB::ErrorType>> {
    let style = font(LEGEND_PX);
    let row_h = (LEGEND_PX * 1.45) as i32;
    let key_w = 26;
    let pad = 8;
    let mut text_w = 0;
    for (label, _) in entries {
        text_w = text_w.max(area.estimate_text_size(label, &style)?.0 as i32);
    }
    let w = pad * 2 + key_w + 6 + text_w;
    let h = pad * 2 + row_h * entries.len() as i32;
    area.draw(&Rectangle::new([(x, y), (x + w, y + h)], WHITE.filled()))?;
    area.draw(&Rectangle::new(
        [(x, y), (x + w, y + h)],
        ShapeStyle::from(&RGBColor(120, 120, 120)).stroke_width(1),
    ))?;
    for (i, (label, key)) in entries.iter().enumerate() {
        let cy = y + pad + row_h * i as i32 + row_h / 2;
        let kx = x + pad;
        match *key {
            Key::Line(c, width, dashed) => {
                let s = c.stroke_width(width);
                if dashed {
                    area.draw(&PathElement::new(vec![(kx, cy), (kx + 10, cy)], s))?;
                    area.draw(&PathElement::new(vec![(kx + 16, cy), (kx + key_w, cy)], s))?;
                } else {
                    area.draw(&PathElement::new(vec![(kx, cy), (kx + key_w, cy)], s))?;
                }
            }
            Key::Dot(c) => {
                let at = (kx + key_w / 2, cy);
                area.draw(&Circle::new(at, 5, c.filled()))?;
                area.draw(&Circle::new(at, 5, RGBColor(60, 60, 60).stroke_width(1)))?;
            }
            Key::Cross(c) => {
                area.draw(&Cross::new((kx + key_w / 2, cy), 5, c.stroke_width(2)))?;
            }
            Key::Plus(c) => {
                let (mx, s) = (kx + key_w / 2, c.stroke_width(3));
                area.draw(&PathElement::new(vec![(mx - 8, cy), (mx + 8, cy)], s))?;
                area.draw(&PathElement::new(vec![(mx, cy - 8), (mx, cy + 8)], s))?;
            }
        }
        area.draw_text(
            label,
            &style.pos(text_anchor::Pos::new(
                text_anchor::HPos::Left,
                text_anchor::VPos::Center,
            )),
            (kx + key_w + 6, cy),
        )?;
    }
    Ok(h)
}

/// The axes every main panel shares: descriptions with units, tick labels
/// formatted for the span, no minor grid and a light major one. One place,
/// so the figures of a report look alike.
pub(crate) fn draw_axes<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    x_desc: &str,
    y_desc: &str,
    (x_span, y_span): (f64, f64),
) -> FigResult<DB> {
    let xf = tick_formatter(x_span);
    let yf = tick_formatter(y_span);
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .axis_desc_style(font(DESC_PX))
        .label_style(font(TICK_PX))
        .x_label_formatter(&xf)
        .y_label_formatter(&yf)
        .light_line_style(TRANSPARENT)
        .bold_line_style(RGBColor(218, 218, 218))
        .draw()
}

/// The series legend of a main panel, upper right, on a translucent box.
pub(crate) fn draw_legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
) -> FigResult<DB> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .margin(12)
        .legend_area_size(30)
        .label_font(font(LEGEND_PX))
        .background_style(WHITE.mix(0.9))
        .border_style(RGBColor(120, 120, 120))
        .draw()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_png_holds_the_pixels_exactly() {
        // encode_png filters by Paeth, not as plotters' BitMapBackend
        // would: the bytes differ, the pixels must not. Decoded by the
        // `png` crate's reader (the encoder's counterpart), the pixels
        // must be the ones given, for a figure-like image (flat runs, an
        // edge) and a noisy one.
        let size = (37u32, 23u32);
        let noisy: Vec<u8> = (0..size.0 * size.1 * 3)
            .map(|i| (i * 7 % 251) as u8)
            .collect();
        let flat: Vec<u8> = (0..size.0 * size.1 * 3)
            .map(|i| {
                if (i / 3) % size.0 < 20 {
                    255
                } else {
                    (i % 3 * 90) as u8
                }
            })
            .collect();
        let dir = std::env::temp_dir().join(format!("rangefit-png-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        for (k, pixels) in [noisy, flat].iter().enumerate() {
            let path = dir.join(format!("{k}.png"));
            encode_png(&path, pixels, size).unwrap();
            let decoder = png::Decoder::new(fs::File::open(&path).unwrap());
            let mut reader = decoder.read_info().unwrap();
            let mut got = vec![0u8; reader.output_buffer_size()];
            let info = reader.next_frame(&mut got).unwrap();
            assert_eq!((info.width, info.height), size);
            assert_eq!(info.color_type, png::ColorType::Rgb);
            assert_eq!(&got[..info.buffer_size()], &pixels[..], "image {k}");
        }
        fs::remove_dir_all(&dir).unwrap();
    }
}
