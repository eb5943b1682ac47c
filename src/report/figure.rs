//! Drawing one figure to both PNG and SVG, with an embedded font.
//!
//! plotters is built without its `ttf` feature (no system fonts, no
//! fontconfig), so PNG text would have no glyphs; instead DejaVu Sans is
//! compiled into the binary and registered with plotters' `ab_glyph` font
//! table under the family name `sans-serif`. The SVG backend writes `<text
//! font-family="sans-serif">`, which every viewer can show, and uses the same
//! font to lay text out, so both files have the same layout.
//!
//! Each figure is one [`Figure`] value drawn twice, into an in-memory bitmap
//! (encoded to PNG by the `image` crate) and into an SVG string; both are
//! written with [`atomic_write`] so that no half-written figure is left.

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::error::{Error, Result};
use crate::fsutil::atomic_write;

/// DejaVu Sans (Bitstream Vera licence, see assets/fonts/DejaVuSans-LICENSE.txt).
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// The font family every figure uses.
pub const FONT_FAMILY: &str = "sans-serif";

/// Registers the embedded font with plotters (once per process).
pub fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bytes are a valid TTF compiled in; a failure here is a build defect.
        if plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, FONT).is_err() {
            panic!("embedded DejaVuSans.ttf was rejected by ab_glyph");
        }
    });
}

/// Text sizes, px, shared by all figures so that they look like one set.
pub mod size {
    /// Figure titles.
    pub const TITLE: f64 = 22.0;
    /// Axis descriptions.
    pub const AXIS: f64 = 17.0;
    /// Tick labels and legends.
    pub const TICK: f64 = 14.0;
}

/// A categorical palette (Tableau 10): distinct hues that survive both
/// light backgrounds and mild colour-vision deficiency.
pub const PALETTE: [RGBColor; 10] = [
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

/// Colour of series `i`.
pub fn colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// The baseline's colour in every figure: black, distinct from the palette.
pub const BASELINE: RGBColor = RGBColor(0, 0, 0);

/// A text style in the embedded font.
pub fn text(px: f64) -> TextStyle<'static> {
    (FONT_FAMILY, px).into_font().color(&BLACK)
}

/// Result of drawing on a plotters area, with the backend error flattened.
pub type DrawResult = std::result::Result<(), String>;

/// Converts a plotters error into a message.
pub fn de<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// Something that can be drawn on any plotters backend.
pub trait Figure {
    /// Width and height, px.
    fn size(&self) -> (u32, u32);
    /// Draws onto `root` (already the full figure, not yet filled).
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult;
}

/// The two files of a drawn figure.
#[derive(Debug, Clone, PartialEq)]
pub struct FigureFiles {
    /// The PNG.
    pub png: PathBuf,
    /// The SVG.
    pub svg: PathBuf,
    /// Width and height, px (the same for both).
    pub size: (u32, u32),
}

/// Draws `fig` to `dir/stem.png` and `dir/stem.svg`.
pub fn save(fig: &impl Figure, dir: &Path, stem: &str) -> Result<FigureFiles> {
    register_font();
    let (w, h) = fig.size();
    let png = dir.join(format!("{stem}.png"));
    let svg = dir.join(format!("{stem}.svg"));
    let plot_err = |path: &Path, message: String| Error::Plot { path: path.to_path_buf(), message };

    let mut rgb = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_err(&png, de(e)))?;
        fig.draw(&root).map_err(|m| plot_err(&png, m))?;
        root.present().map_err(|e| plot_err(&png, de(e)))?;
    }
    let mut encoded = Vec::new();
    {
        use image::codecs::png::{CompressionType, FilterType, PngEncoder};
        use image::ImageEncoder;
        // Best compression: figures are written once and read many times (and committed).
        PngEncoder::new_with_quality(&mut encoded, CompressionType::Best, FilterType::Adaptive)
            .write_image(&rgb, w, h, image::ExtendedColorType::Rgb8)
            .map_err(|e| plot_err(&png, e.to_string()))?;
    }
    atomic_write(&png, &encoded)?;

    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_err(&svg, de(e)))?;
        fig.draw(&root).map_err(|m| plot_err(&svg, m))?;
        root.present().map_err(|e| plot_err(&svg, de(e)))?;
    }
    atomic_write(&svg, text.as_bytes())?;
    Ok(FigureFiles { png, svg, size: (w, h) })
}

/// Draws a legend panel: one coloured swatch and label per entry, top-down,
/// in its own area beside the plot so that it never hides data.
pub fn draw_legend<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, title: &str, entries: &[(String, RGBColor, bool)]) -> DrawResult {
    let style = text(size::TICK);
    let line = (size::TICK * 1.6) as i32;
    let mut y = 8;
    if !title.is_empty() {
        area.draw(&Text::new(title.to_string(), (6, y), text(size::TICK + 1.0))).map_err(de)?;
        y += line + 2;
    }
    for (label, c, band) in entries {
        let mid = y + line / 2 - 2;
        if *band {
            area.draw(&Rectangle::new([(6, mid - 6), (34, mid + 6)], c.mix(0.25).filled())).map_err(de)?;
        }
        area.draw(&PathElement::new(vec![(6, mid), (34, mid)], c.stroke_width(3))).map_err(de)?;
        area.draw(&Text::new(label.clone(), (42, y + 2), style.clone())).map_err(de)?;
        y += line;
    }
    Ok(())
}

/// Width, px, of `s` in the embedded font at `px` (0 if it cannot be laid out).
pub fn text_width(s: &str, px: f64) -> u32 {
    register_font();
    text(px).font.box_size(s).map_or(0, |(w, _)| w)
}

/// Width, px, a legend panel needs for `labels` (swatch + longest label + padding).
pub fn legend_width(title: &str, labels: &[String]) -> u32 {
    let widest = labels.iter().map(|l| text_width(l, size::TICK)).max().unwrap_or(0);
    widest.max(text_width(title, size::TICK + 1.0)) + 56
}

/// A tick label with no useless decimals: `40` not `40.0`, `0.25` not `0.250`.
pub fn tick(v: &f64) -> String {
    if (v - v.round()).abs() < 1e-9 * v.abs().max(1.0) {
        return format!("{:.0}", v.round() + 0.0); // + 0.0 turns -0 into 0
    }
    let s = format!("{v:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// [`tick`] with thousands as `k` and millions as `M` (`250k`, `1.5M`), for step counts.
pub fn tick_si(v: &f64) -> String {
    match v.abs() {
        a if a >= 1e6 => format!("{}M", tick(&(v / 1e6))),
        a if a >= 1e4 => format!("{}k", tick(&(v / 1e3))),
        _ => tick(v),
    }
}

/// The grid colour of every chart: light, and only at labelled ticks.
pub const GRID: RGBColor = RGBColor(225, 225, 225);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_drop_useless_decimals() {
        let t: Vec<String> = [40.0, -0.0, 0.25, 2.5, -1.125, 1e6].iter().map(tick).collect();
        assert_eq!(t, ["40", "0", "0.25", "2.5", "-1.125", "1000000"]);
        let t: Vec<String> = [500.0, 25_000.0, 250_000.0, 1_500_000.0].iter().map(tick_si).collect();
        assert_eq!(t, ["500", "25k", "250k", "1.5M"]);
    }

    #[test]
    fn embedded_font_registers() {
        // Without a registered font, plotters' ab_glyph backend cannot lay text out at all.
        let (w, wide) = (text_width("navrl", size::TICK), text_width("navrl navrl", size::TICK));
        assert!(w > 20 && wide > 2 * w, "{w} {wide}");
    }
}
