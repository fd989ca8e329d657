//! Text on a bitmap with each glyph rasterised once per size, rather than
//! at every label.
//!
//! plotters' `ab_glyph` text rasterises every glyph's outline each time a
//! string is drawn, and a figure draws the same few characters (tick
//! digits, a minus sign, the axis letters) dozens of times, at twice the
//! size on the supersampled bitmap ([`super::supersample`]): that
//! rasterising was a tenth of a paper-sized report's CPU time. [`draw_text`]
//! lays a string out and places its pixels exactly as plotters does (the
//! same kerning and advances in the same `f32` order, the same truncations,
//! the same anchor and rotation arithmetic, the pixels blended through the
//! backend's own `draw_pixel` in the same order), but takes each glyph's
//! coverage from a per-thread cache keyed by face, size and character. The
//! unit test checks the bitmap is the one plotters draws, byte for byte.

use ab_glyph::{Font, FontRef, ScaleFont};
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{BackendColor, FontStyle};
use plotters_backend::{BackendCoord, BackendTextStyle, DrawingBackend, DrawingErrorKind};
use std::cell::RefCell;
use std::collections::HashMap;
use std::rc::Rc;
use std::sync::OnceLock;

/// A glyph's covered pixels, relative to the pen: (x, y, coverage), in the
/// order the rasteriser gives them, pixels of no coverage left out (a
/// blend at alpha 0 changes nothing).
type Coverage = Rc<[(i32, i32, f32)]>;

/// Covered pixels kept per thread before the cache starts over (12 bytes
/// each, so 12 MB): room for a report's few hundred glyphs (some 80
/// characters at half a dozen sizes, a few hundred to a few thousand
/// pixels each at twice the size), but a title shrunk to fit takes a size
/// of its own, and a process that draws many reports must not keep every
/// one.
const MOST_PIXELS: usize = 1 << 20;

/// The glyphs of one thread, and how many pixels they hold.
#[derive(Default)]
struct Cache {
    glyphs: HashMap<(bool, u32, char), Coverage>,
    pixels: usize,
}

thread_local! {
    static CACHE: RefCell<Cache> = RefCell::new(Cache::default());
}

/// The two bundled faces, parsed once.
fn faces() -> Option<&'static (FontRef<'static>, FontRef<'static>)> {
    static FACES: OnceLock<Option<(FontRef<'static>, FontRef<'static>)>> = OnceLock::new();
    FACES
        .get_or_init(|| {
            let regular = FontRef::try_from_slice(super::render::REGULAR_TTF).ok()?;
            let bold = FontRef::try_from_slice(super::render::BOLD_TTF).ok()?;
            Some((regular, bold))
        })
        .as_ref()
}

/// Draws `text` in `style` at `pos` on `back` as plotters' default
/// `DrawingBackend::draw_text` would with the bundled fonts registered
/// ([`super::render::ensure_fonts`]); `None` for a family other than the
/// bundled one (the caller then lets plotters draw it).
pub(crate) fn draw_text<DB: DrawingBackend, S: BackendTextStyle>(
    back: &mut DB,
    text: &str,
    style: &S,
    pos: BackendCoord,
) -> Option<Result<(), DrawingErrorKind<DB::ErrorType>>> {
    let family = style.family();
    if family.as_str() != super::render::FAMILY && family.as_str() != "sans-serif" {
        return None;
    }
    let (regular, bold) = faces()?;
    // plotters' registry falls back to the regular face for any style it
    // was not given (only bold was).
    let is_bold = matches!(style.style(), FontStyle::Bold);
    let face = if is_bold { bold } else { regular };
    let color = style.color();
    if color.alpha == 0.0 {
        return Some(Ok(()));
    }
    let size = style.size();
    let scaled = face.as_scaled(size as f32);
    // The layout box, as plotters estimates it: advances then kerning,
    // summed in f32, and the height from the em size.
    let (width, height) = {
        let mut x_px = 0f32;
        let mut prev = None;
        for c in text.chars() {
            let id = scaled.glyph_id(c);
            x_px += scaled.h_advance(id);
            if let Some(p) = prev {
                x_px += scaled.kern(p, id);
            }
            prev = Some(id);
        }
        (x_px as i32, (size / 1.24) as i32)
    };
    let dx = match style.anchor().h_pos {
        HPos::Left => 0,
        HPos::Right => -width,
        HPos::Center => -width / 2,
    };
    let dy = match style.anchor().v_pos {
        VPos::Top => 0,
        VPos::Center => -height / 2,
        VPos::Bottom => -height,
    };
    let trans = style.transform();
    let (w, h) = back.get_size();
    let mut pen = 0f32;
    let mut prev: Option<char> = None;
    for c in text.chars() {
        if let Some(p) = prev {
            pen += scaled.kern(scaled.glyph_id(p), scaled.glyph_id(c));
        }
        prev = Some(c);
        let glyph = coverage(&scaled, is_bold, size, c);
        let x_shift = pen as i32;
        for &(x, y, a) in glyph.iter() {
            let (x, y) = trans.transform(x + x_shift + dx, y + dy);
            let (x, y) = (pos.0 + x, pos.1 + y);
            if x >= 0 && x < w as i32 && y >= 0 && y < h as i32 {
                let mixed = BackendColor {
                    alpha: color.alpha * f64::from(a),
                    rgb: color.rgb,
                };
                if let Err(e) = back.draw_pixel((x, y), mixed) {
                    return Some(Err(e));
                }
            }
        }
        pen += scaled.h_advance(scaled.glyph_id(c));
    }
    Some(Ok(()))
}

/// The covered pixels of `c` at `size` in the face `scaled`, relative to
/// the pen (the glyph's box moved down by half the size, as plotters
/// places it), from the cache or rasterised into it.
fn coverage(
    scaled: &ab_glyph::PxScaleFont<&FontRef<'static>>,
    is_bold: bool,
    size: f64,
    c: char,
) -> Coverage {
    let key = (is_bold, (size as f32).to_bits(), c);
    if let Some(g) = CACHE.with(|m| m.borrow().glyphs.get(&key).cloned()) {
        return g;
    }
    let mut pixels = Vec::new();
    if let Some(q) = scaled.outline_glyph(scaled.scaled_glyph(c)) {
        let y_shift = ((size as f32) / 2.0 + q.px_bounds().min.y) as i32;
        q.draw(|x, y, a| {
            if a > 0.0 {
                pixels.push((x as i32, y as i32 + y_shift, a));
            }
        });
    }
    let g: Coverage = pixels.into();
    CACHE.with(|m| {
        let mut m = m.borrow_mut();
        if m.pixels + g.len() > MOST_PIXELS {
            *m = Cache::default();
        }
        m.pixels += g.len();
        m.glyphs.insert(key, g.clone());
    });
    g
}

#[cfg(test)]
mod tests {
    use super::*;
    use plotters::backend::BitMapBackend;
    use plotters::style::{FontDesc, FontTransform, IntoFont, TextStyle};
    use plotters_backend::text_anchor::Pos;

    #[test]
    fn the_pixels_are_plotters_own() {
        // Strings with kerning pairs, minus signs, digits, units and an
        // unmapped character; sizes of the figures' labels and odd ones;
        // both faces; every anchor; the rotations; translucent and opaque
        // colours; positions that clip at every edge. Each drawn twice, so
        // the second comes from the cache.
        super::super::render::ensure_fonts().unwrap();
        let size = (220u32, 160u32);
        let texts = [
            "AV To 1234",
            "−0.25 m",
            "Range residuals, deep.log",
            "σ ≈ 0.9 m ☃",
            "",
        ];
        let anchors = [
            Pos::new(HPos::Left, VPos::Top),
            Pos::new(HPos::Center, VPos::Center),
            Pos::new(HPos::Right, VPos::Bottom),
        ];
        let transforms = [
            FontTransform::None,
            FontTransform::Rotate90,
            FontTransform::Rotate180,
            FontTransform::Rotate270,
        ];
        let (mut cases, mut drew) = (0, 0);
        for (k, text) in texts.iter().enumerate() {
            for (size_px, bold) in [(30.0, false), (36.0, true), (52.0, false), (17.3, true)] {
                for (a, anchor) in anchors.iter().enumerate() {
                    let trans = transforms[(k + a) % 4].clone();
                    let alpha = if a == 1 { 0.6 } else { 1.0 };
                    let style = if bold {
                        FontStyle::Bold
                    } else {
                        FontStyle::Normal
                    };
                    let font = FontDesc::new(super::super::render::FAMILY.into(), size_px, style)
                        .transform(trans);
                    let text_style = TextStyle {
                        font,
                        color: BackendColor {
                            alpha,
                            rgb: (20, 60, 200),
                        },
                        pos: *anchor,
                    };
                    let at = [(110, 80), (3, 5), (210, 150)][(k + a) % 3];
                    let (mut ours, mut theirs) = (
                        vec![255u8; (size.0 * size.1 * 3) as usize],
                        vec![255u8; (size.0 * size.1 * 3) as usize],
                    );
                    {
                        let mut b = BitMapBackend::with_buffer(&mut ours, size);
                        for _ in 0..2 {
                            draw_text(&mut b, text, &text_style, at).unwrap().unwrap();
                        }
                    }
                    {
                        let mut b = BitMapBackend::with_buffer(&mut theirs, size);
                        for _ in 0..2 {
                            b.draw_text(text, &text_style, at).unwrap();
                        }
                    }
                    assert!(ours == theirs, "{text:?} {size_px} bold {bold} anchor {a}");
                    cases += 1;
                    drew += usize::from(ours.iter().any(|&v| v != 255));
                }
            }
        }
        assert_eq!(cases, 60);
        // Some placements rotate the text off the bitmap; most must not.
        assert!(drew >= 36, "{drew} of the 48 non-empty cases drew");
    }

    #[test]
    fn the_cache_stays_bounded() {
        // Glyphs at ever new sizes (a title shrunk to fit in each of many
        // reports): the cache starts over rather than growing past its
        // bound by more than the glyph that crossed it.
        std::thread::spawn(|| {
            let (regular, _) = faces().unwrap();
            let mut largest = 0;
            for k in 0..400 {
                let size = 40.0 + k as f64 * 0.25;
                let scaled = regular.as_scaled(size as f32);
                for c in "Wave Glider 0123456789".chars() {
                    largest = largest.max(coverage(&scaled, false, size, c).len());
                    let held = CACHE.with(|m| m.borrow().pixels);
                    assert!(held <= MOST_PIXELS + largest, "{held} pixels held");
                }
            }
            // It did start over, and what it holds is counted right.
            CACHE.with(|m| {
                let m = m.borrow();
                let counted: usize = m.glyphs.values().map(|g| g.len()).sum();
                assert_eq!(counted, m.pixels);
                assert!(m.glyphs.len() < 400 * 16, "{} glyphs", m.glyphs.len());
            });
        })
        .join()
        .unwrap();
    }

    #[test]
    fn other_families_are_left_to_plotters() {
        let mut buf = vec![255u8; 30 * 20 * 3];
        let mut b = BitMapBackend::with_buffer(&mut buf, (30, 20));
        let style = TextStyle::from(("monospace", 12.0).into_font());
        assert!(draw_text(&mut b, "x", &style, (0, 0)).is_none());
    }
}
