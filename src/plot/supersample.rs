//! Anti-aliased PNGs by supersampling: a figure is drawn on a bitmap
//! [`FACTOR`] times larger in each direction and averaged down, `FACTOR` ×
//! `FACTOR` pixels into one (a box filter), before it is encoded.
//!
//! plotters' bitmap backend anti-aliases only one-pixel lines (Wu's
//! algorithm) and glyphs; wider lines, circles and filled polygons come out
//! with stair-stepped edges, which is most of a figure (residual dots, the
//! ellipse, the model curves, the σ bands). Rendering those at `FACTOR`×
//! and averaging gives every edge `FACTOR`² + 1 levels of coverage.
//! One-pixel lines keep plotters' own anti-aliasing at the figure's
//! resolution (a dense track drawn at `FACTOR`× comes out thicker, its
//! segments shorter than its width).
//!
//! The figure code does not change: [`Supersampled`] is a
//! [`DrawingBackend`] of the figure's own size in pixels that scales every
//! coordinate, stroke width, radius and font size by `FACTOR` on its way to
//! the large bitmap, so layout (text measured at the figure's size, tick
//! spacing, margins) is the same as before and the SVG, drawn by the same
//! function on its own backend, is unchanged.

use plotters::backend::BitMapBackend;
use plotters::style::{FontDesc, TextStyle};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind,
};

/// Pixels per figure pixel in each direction. 2 gives an edge 5 levels of
/// coverage for 4 times the pixels; 3 gives 10 and looks smoother still,
/// but adds about three times the CPU time to a report (measured on the
/// deep sample: +55 ms with 2, +165 ms with 3, over 70 ms without), most
/// of it filling, faulting in and averaging the large bitmaps. Another
/// factor needs [`downsample`] rewritten for its blocks (a compile-time
/// check there says so).
pub(crate) const FACTOR: u32 = 2;

type Error = DrawingErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>;

/// A [`DrawingBackend`] of the figure's size drawing on a bitmap
/// [`FACTOR`] times larger (see the module docs).
pub(crate) struct Supersampled<'a> {
    inner: BitMapBackend<'a>,
    size: (u32, u32),
    /// Whether the large bitmap still holds an earlier figure's pixels
    /// ([`Supersampled::reusing`]), to be cleared before the first drawing
    /// that does not paint over every one of them.
    stale: bool,
}

/// A colour and a stroke width: a style scaled to the large bitmap.
struct Stroke {
    color: BackendColor,
    width: u32,
}

impl BackendStyle for Stroke {
    fn color(&self) -> BackendColor {
        self.color
    }
    fn stroke_width(&self) -> u32 {
        self.width
    }
}

const K: i32 = FACTOR as i32;

/// The large bitmap's pixel at the centre of figure pixel `p`.
fn centre(p: BackendCoord) -> BackendCoord {
    (p.0 * K + K / 2, p.1 * K + K / 2)
}

fn scaled<S: BackendStyle>(style: &S) -> Stroke {
    Stroke {
        color: style.color(),
        width: style.stroke_width() * FACTOR,
    }
}

impl<'a> Supersampled<'a> {
    /// A backend of `size` figure pixels drawing into `buf`, an RGB buffer
    /// of `size` × [`FACTOR`] (see [`buffer_len`]).
    pub(crate) fn new(buf: &'a mut [u8], size: (u32, u32)) -> Supersampled<'a> {
        let big = (size.0 * FACTOR, size.1 * FACTOR);
        Supersampled {
            inner: BitMapBackend::with_buffer(buf, big),
            size,
            stale: false,
        }
    }

    /// As [`Supersampled::new`] on a bitmap that holds whatever an earlier
    /// figure left ([`with_canvas`]): the figure sees a zeroed bitmap, as
    /// with `new` on a fresh one, but the clearing pass is skipped when
    /// the first drawing paints every pixel opaque (every report figure
    /// starts by filling its background), which would overwrite it.
    pub(crate) fn reusing(buf: &'a mut [u8], size: (u32, u32)) -> Supersampled<'a> {
        Supersampled {
            stale: true,
            ..Supersampled::new(buf, size)
        }
    }

    /// Clears a stale bitmap (see [`Supersampled::reusing`]) before a
    /// drawing that leaves some of its pixels as they are: zero bytes, as
    /// a fresh bitmap holds, are an opaque black fill.
    fn settle(&mut self) -> Result<(), Error> {
        if std::mem::take(&mut self.stale) {
            let big = (self.size.0 as i32 * K, self.size.1 as i32 * K);
            let black = BackendColor {
                alpha: 1.0,
                rgb: (0, 0, 0),
            };
            self.inner.draw_rect((0, 0), big, &black, true)?;
        }
        Ok(())
    }

    /// Fills the large pixels `[x0, x1) × [y0, y1)`.
    fn fill(
        &mut self,
        (x0, y0): BackendCoord,
        (x1, y1): BackendCoord,
        c: BackendColor,
    ) -> Result<(), Error> {
        if self.stale {
            // An opaque fill of the whole bitmap paints over every stale
            // pixel (plotters writes an opaque fill, it does not blend it).
            // Asked only while stale: this runs for every pixel of a
            // one-pixel line.
            let (w, h) = (self.size.0 as i32 * K, self.size.1 as i32 * K);
            if c.alpha >= 1.0 && x0 <= 0 && y0 <= 0 && x1 >= w && y1 >= h {
                self.stale = false;
            } else {
                self.settle()?;
            }
        }
        self.inner.draw_rect((x0, y0), (x1, y1), &c, true)
    }
}

/// Bytes of the large RGB buffer behind a figure of `size` pixels.
pub(crate) fn buffer_len(size: (u32, u32)) -> usize {
    (size.0 * FACTOR) as usize * (size.1 * FACTOR) as usize * 3
}

thread_local! {
    /// This thread's large bitmap, kept from one figure to the next.
    static CANVAS: std::cell::RefCell<Vec<u8>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Largest bitmap a thread keeps between figures (bytes): a report's
/// largest figure, the track map, needs 14.6 MB.
const KEEP_AT_MOST: usize = 32 << 20;

/// Runs `draw` on an RGB buffer of [`buffer_len`]`(size)` bytes, reusing
/// the thread's last one, and says whether it is stale: true when it holds
/// an earlier figure's pixels, for [`Supersampled::reusing`], which clears
/// them unless the figure paints over them all; false when it is zeroed,
/// as a fresh `vec![0; n]`. A report draws its five figures on two
/// threads, 8–15 MB of large bitmap each: freshly allocated, every 4 kB
/// page of them is a page fault on first touch, which was a quarter of a
/// paper-sized report's CPU time; a kept one is mapped already, and
/// clearing it before its background is filled was a pass over it for
/// nothing.
pub(crate) fn with_canvas<T>(size: (u32, u32), draw: impl FnOnce(&mut [u8], bool) -> T) -> T {
    let n = buffer_len(size);
    let mut buf = CANVAS.with(|c| std::mem::take(&mut *c.borrow_mut()));
    let stale = buf.capacity() >= n && !buf.is_empty();
    if buf.capacity() < n {
        // Growing would copy the old figure's pixels only to clear them.
        // Zeroed by the allocator: a large block comes straight from the
        // kernel's zero pages, so nothing is written until the figure
        // draws (and the huge pages are asked for before that).
        buf = vec![0u8; n];
        huge_pages(&buf);
    } else {
        // Any tail a larger figure needs beyond the last one is zeroed.
        buf.resize(n, 0);
    }
    let out = draw(&mut buf, stale);
    if buf.capacity() <= KEEP_AT_MOST {
        CANVAS.with(|c| *c.borrow_mut() = buf);
    }
    out
}

/// Asks Linux to back `buf`'s pages with 2 MB pages where it
/// can (transparent huge pages, `madvise` mode): a 15 MB bitmap is then 8
/// page faults rather than 3,600. Advice only: where the kernel says no,
/// or elsewhere than Linux, nothing changes.
fn huge_pages(buf: &Vec<u8>) {
    #[cfg(target_os = "linux")]
    {
        const HUGE: usize = 2 << 20;
        let start = buf.as_ptr() as usize;
        let end = start + buf.capacity();
        let (a, b) = (start.div_ceil(HUGE) * HUGE, end / HUGE * HUGE);
        if b > a {
            // SAFETY: [a, b) lies inside `buf`'s allocation; MADV_HUGEPAGE
            // changes how its pages are backed, never their contents or
            // what may access them.
            unsafe {
                libc::madvise(a as *mut libc::c_void, b - a, libc::MADV_HUGEPAGE);
            }
        }
    }
}

/// Averages `big` (RGB, `size` × [`FACTOR`]) down to `size`: each output
/// pixel the rounded mean of its 2 × 2 block.
///
/// Most of a figure is white background: a run of [`WHITE_RUN`] output
/// pixels whose blocks are all white (checked by one AND over their bytes,
/// which the compiler vectorises) is written white without the sums,
/// which are what cost (they cannot be vectorised across the interleaved
/// channels). Measured on the deep sample's track map at 2640 × 1840 (best
/// of 20): 1.4 ms against 3.4 ms summing every block, and 1.8-2.1 ms for
/// the same check written for any factor, which is why this is for 2 only.
pub(crate) fn downsample(big: &[u8], size: (u32, u32)) -> Vec<u8> {
    const _: () = assert!(FACTOR == 2, "downsample averages 2 × 2 blocks");
    let (w, h) = (size.0 as usize, size.1 as usize);
    let big_row = w * 6;
    let mut out = vec![0u8; w * h * 3];
    for (out_row, rows) in out
        .chunks_exact_mut(w * 3)
        .zip(big.chunks_exact(big_row * 2))
    {
        let (r0, r1) = rows.split_at(big_row);
        // Whole runs as arrays (their length known, the loops unrolled),
        // then the row's last, shorter one.
        let (o_runs, o_rest) = out_row.as_chunks_mut::<{ WHITE_RUN * 3 }>();
        let (a_runs, a_rest) = r0.as_chunks::<{ WHITE_RUN * 6 }>();
        let (b_runs, b_rest) = r1.as_chunks::<{ WHITE_RUN * 6 }>();
        for ((o, a), b) in o_runs.iter_mut().zip(a_runs).zip(b_runs) {
            average_run(a, b, o);
        }
        average_run(a_rest, b_rest, o_rest);
    }
    out
}

/// One run of [`downsample`]: `a` and `b` the run's bytes in the two large
/// rows, `out` its output pixels.
#[inline(always)]
fn average_run(a: &[u8], b: &[u8], out: &mut [u8]) {
    let white = a.iter().zip(b).fold(255u8, |acc, (&x, &y)| acc & x & y);
    if white == 255 {
        out.fill(255);
        return;
    }
    // The two rows summed byte by byte; then channel c of output pixel i
    // is bytes 6i + c and 6i + 3 + c of the sums.
    let mut sum = [0u16; WHITE_RUN * 6];
    let sum = &mut sum[..a.len()];
    for ((s, &x), &y) in sum.iter_mut().zip(a).zip(b) {
        *s = u16::from(x) + u16::from(y);
    }
    for (o, s) in out.chunks_exact_mut(3).zip(sum.chunks_exact(6)) {
        o[0] = ((s[0] + s[3] + 2) >> 2) as u8;
        o[1] = ((s[1] + s[4] + 2) >> 2) as u8;
        o[2] = ((s[2] + s[5] + 2) >> 2) as u8;
    }
}

/// Output pixels checked for white at a time in [`downsample`]: long
/// enough for the check to run at vector speed, short enough that a
/// figure's lines and dots leave most runs white.
const WHITE_RUN: usize = 16;

impl DrawingBackend for Supersampled<'_> {
    type ErrorType = <BitMapBackend<'static> as DrawingBackend>::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.size
    }

    fn ensure_prepared(&mut self) -> Result<(), Error> {
        self.inner.ensure_prepared()
    }

    fn present(&mut self) -> Result<(), Error> {
        self.inner.present()
    }

    fn draw_pixel(&mut self, p: BackendCoord, c: BackendColor) -> Result<(), Error> {
        self.fill((p.0 * K, p.1 * K), (p.0 * K + K, p.1 * K + K), c)
    }

    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), Error> {
        let c = style.color();
        if c.alpha == 0.0 || style.stroke_width() == 0 {
            return Ok(());
        }
        let w = style.stroke_width() as i32;
        if from.0 == to.0 || from.1 == to.1 {
            // Axis-aligned: a one-pixel line covers its end pixels
            // (plotters' convention), a wider one runs from centre to centre.
            let (lo, hi) = (
                (from.0.min(to.0), from.1.min(to.1)),
                (from.0.max(to.0), from.1.max(to.1)),
            );
            let (a, b) = if w == 1 {
                ((lo.0 * K, lo.1 * K), (hi.0 * K + K, hi.1 * K + K))
            } else {
                let (clo, chi) = (centre(lo), centre(hi));
                let (t0, t1) = (-(K * w) / 2, -(K * w) / 2 + K * w);
                if from.1 == to.1 {
                    ((clo.0, clo.1 + t0), (chi.0, clo.1 + t1))
                } else {
                    ((clo.0 + t0, clo.1), (clo.0 + t1, chi.1))
                }
            };
            return self.fill(a, b, c);
        }
        if w == 1 {
            // Already anti-aliased by plotters (Wu's algorithm) at the
            // figure's resolution: drawn so, each pixel a block, as before.
            return plotters_backend::rasterizer::draw_line(self, from, to, style);
        }
        self.settle()?;
        self.inner
            .draw_line(centre(from), centre(to), &scaled(style))
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        ul: BackendCoord,
        br: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), Error> {
        if !fill {
            return plotters_backend::rasterizer::draw_rect(self, ul, br, style, fill);
        }
        // The bitmap's filled rectangle excludes its bottom-right corner.
        let (lo, hi) = (
            (ul.0.min(br.0), ul.1.min(br.1)),
            (ul.0.max(br.0), ul.1.max(br.1)),
        );
        self.fill((lo.0 * K, lo.1 * K), (hi.0 * K, hi.1 * K), style.color())
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), Error> {
        if style.color().alpha == 0.0 || style.stroke_width() == 0 {
            return Ok(());
        }
        if style.stroke_width() == 1 {
            // Segment by segment, as plotters draws one-pixel paths.
            let mut last: Option<BackendCoord> = None;
            for p in path {
                if let Some(q) = last {
                    self.draw_line(q, p, style)?;
                }
                last = Some(p);
            }
            return Ok(());
        }
        let mut points: Vec<BackendCoord> = path.into_iter().map(centre).collect();
        // A repeated point is a zero-length segment, whose direction
        // plotters' polygonizer would divide by zero to find.
        points.dedup();
        self.settle()?;
        self.inner.draw_path(points, &scaled(style))
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        c: BackendCoord,
        r: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), Error> {
        self.settle()?;
        self.inner
            .draw_circle(centre(c), r * FACTOR + FACTOR / 2, &scaled(style), fill)
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Result<(), Error> {
        let points: Vec<BackendCoord> = vert.into_iter().map(centre).collect();
        self.settle()?;
        self.inner.fill_polygon(points, &style.color())
    }

    fn draw_text<T: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &T,
        pos: BackendCoord,
    ) -> Result<(), Error> {
        // The same face, FACTOR times the size, anchored at the same point.
        let font = FontDesc::new(
            style.family(),
            style.size() * f64::from(FACTOR),
            style.style(),
        )
        .transform(style.transform());
        let big = TextStyle {
            font,
            color: style.color(),
            pos: style.anchor(),
        };
        self.settle()?;
        // Each glyph rasterised once per size (`glyphs`), the same pixels.
        match super::glyphs::draw_text(&mut self.inner, text, &big, centre(pos)) {
            Some(drawn) => drawn,
            None => self.inner.draw_text(text, &big, centre(pos)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_block_averages_to_its_mean() {
        // A 2 × 1 figure: the left pixel's block is half black, half white
        // by rows (rounded), the right one all grey 100.
        let size = (2, 1);
        let k = FACTOR as usize;
        let mut big = vec![0u8; buffer_len(size)];
        for y in 0..k {
            for x in 0..2 * k {
                let v = if x < k {
                    if y < k / 2 {
                        0
                    } else {
                        255
                    }
                } else {
                    100
                };
                let i = (y * 2 * k + x) * 3;
                big[i..i + 3].copy_from_slice(&[v, v, v]);
            }
        }
        let small = downsample(&big, size);
        let white_rows = (k - k / 2) as u32;
        let want = ((255 * white_rows * k as u32 + (k * k) as u32 / 2) / (k * k) as u32) as u8;
        assert_eq!(small, [want, want, want, 100, 100, 100]);
    }

    #[test]
    fn a_pixel_fills_its_block_and_nothing_else() {
        let size = (3, 3);
        let mut big = vec![255u8; buffer_len(size)];
        {
            let mut b = Supersampled::new(&mut big, size);
            b.draw_pixel(
                (1, 1),
                BackendColor {
                    alpha: 1.0,
                    rgb: (0, 0, 0),
                },
            )
            .unwrap();
            b.present().unwrap();
        }
        let small = downsample(&big, size);
        for (i, px) in small.chunks_exact(3).enumerate() {
            let want = if i == 4 { 0 } else { 255 };
            assert_eq!(px, [want, want, want], "pixel {i}");
        }
    }

    #[test]
    fn a_slanted_wide_line_gets_intermediate_shades() {
        // Without supersampling a 3-pixel line's edge is all or nothing;
        // with it the edge pixels take shades between the two colours.
        let size = (40, 40);
        let mut big = vec![255u8; buffer_len(size)];
        {
            let mut b = Supersampled::new(&mut big, size);
            let s = Stroke {
                color: BackendColor {
                    alpha: 1.0,
                    rgb: (0, 0, 0),
                },
                width: 3,
            };
            b.draw_line((2, 5), (37, 30), &s).unwrap();
            b.present().unwrap();
        }
        let small = downsample(&big, size);
        let shades = small
            .chunks_exact(3)
            .filter(|p| p[0] > 20 && p[0] < 235)
            .count();
        let dark = small.chunks_exact(3).filter(|p| p[0] <= 20).count();
        assert!(shades > 30, "{shades} intermediate pixels");
        assert!(dark > 40, "{dark} dark pixels");
    }

    #[test]
    fn a_kept_canvas_comes_back_stale_and_sized() {
        // The first canvas of a thread is zeroed, as a fresh `vec![0; n]`;
        // a later one of no larger size comes back holding the last
        // figure's bytes and says so; a larger one is fresh again.
        std::thread::spawn(|| {
            let big_size = (30, 20);
            let small_size = (7, 5);
            with_canvas(big_size, |b, stale| {
                assert!(!stale);
                assert_eq!(b.len(), buffer_len(big_size));
                assert!(b.iter().all(|&v| v == 0));
                b.fill(200);
            });
            with_canvas(small_size, |b, stale| {
                assert!(stale);
                assert_eq!(b.len(), buffer_len(small_size));
                assert!(b.iter().all(|&v| v == 200));
                b.fill(7);
            });
            // Back up to the kept capacity: the tail beyond the last
            // figure's length is zeroed.
            with_canvas(big_size, |b, stale| {
                assert!(stale);
                assert_eq!(b.len(), buffer_len(big_size));
                let tail = buffer_len(small_size);
                assert!(b[..tail].iter().all(|&v| v == 7));
                assert!(b[tail..].iter().all(|&v| v == 0));
            });
            with_canvas((31, 21), |b, stale| {
                assert!(!stale);
                assert_eq!(b.len(), buffer_len((31, 21)));
                assert!(b.iter().all(|&v| v == 0));
            });
        })
        .join()
        .unwrap();
    }

    /// A small figure's drawing: `background` first (an opaque white fill
    /// of everything, a translucent one, or none), then a dot and a wide
    /// line, on `b`.
    fn draw_sample(b: &mut Supersampled, background: Option<f64>) {
        let size = b.get_size();
        if let Some(alpha) = background {
            let white = BackendColor {
                alpha,
                rgb: (255, 255, 255),
            };
            let far = (size.0 as i32, size.1 as i32);
            b.draw_rect((0, 0), far, &white, true).unwrap();
        }
        let dark = BackendColor {
            alpha: 1.0,
            rgb: (10, 40, 90),
        };
        b.draw_pixel((3, 4), dark).unwrap();
        let s = Stroke {
            color: dark,
            width: 3,
        };
        b.draw_line((1, 2), (15, 9), &s).unwrap();
        b.present().unwrap();
    }

    #[test]
    fn a_reused_canvas_draws_what_a_fresh_one_does() {
        // Whatever the stale bytes, the figure is the one drawn on zeros:
        // with a background that paints everything (nothing to clear),
        // a translucent one (which blends with what is below, so the
        // stale bytes must go first) and none.
        let size = (17, 11);
        for background in [Some(1.0), Some(0.5), None] {
            let mut fresh = vec![0u8; buffer_len(size)];
            draw_sample(&mut Supersampled::new(&mut fresh, size), background);
            let mut reused: Vec<u8> = (0..buffer_len(size))
                .map(|i| (i * 13 % 256) as u8)
                .collect();
            draw_sample(&mut Supersampled::reusing(&mut reused, size), background);
            assert_eq!(
                downsample(&reused, size),
                downsample(&fresh, size),
                "{background:?}"
            );
            assert_eq!(reused, fresh, "{background:?}");
        }
    }

    #[test]
    fn white_runs_average_as_every_block_does() {
        // Runs of white, partly white and coloured blocks, widths that do
        // and do not divide into runs: the same means as each block's own.
        for size in [(1u32, 1u32), (16, 2), (37, 5), (100, 3)] {
            let (w, h) = (size.0 as usize, size.1 as usize);
            let k = FACTOR as usize;
            let big: Vec<u8> = (0..buffer_len(size))
                .map(|i| {
                    let x = (i / 3) % (w * k) / k;
                    if x % 23 < 14 {
                        255
                    } else {
                        (i * 31 % 256) as u8
                    }
                })
                .collect();
            let small = downsample(&big, size);
            for y in 0..h {
                for x in 0..w {
                    for c in 0..3 {
                        let mut s = 0u32;
                        for dy in 0..k {
                            for dx in 0..k {
                                s += u32::from(big[((y * k + dy) * w * k + x * k + dx) * 3 + c]);
                            }
                        }
                        let n = (k * k) as u32;
                        let want = ((s + n / 2) / n) as u8;
                        assert_eq!(small[(y * w + x) * 3 + c], want, "{size:?} {x} {y} {c}");
                    }
                }
            }
        }
    }
}
