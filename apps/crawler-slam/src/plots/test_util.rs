//! Helpers for the plot tests: decoding the written PNG and finding coloured pixels.

use image::RgbImage;
use plotters::style::RGBColor;
use std::path::Path;

/// Decodes a PNG written by a plot function.
pub fn load(path: &Path) -> RgbImage {
    image::open(path).unwrap_or_else(|e| panic!("decoding {}: {e}", path.display())).to_rgb8()
}

/// True when the pixel is within `tolerance` of `color` in every channel.
fn near(pixel: &image::Rgb<u8>, color: RGBColor, tolerance: u8) -> bool {
    let c = [color.0, color.1, color.2];
    pixel.0.iter().zip(c).all(|(&p, c)| p.abs_diff(c) <= tolerance)
}

/// The coordinates of the pixels within a small tolerance of `color`.
pub fn pixels_of(image: &RgbImage, color: RGBColor) -> Vec<(u32, u32)> {
    image.enumerate_pixels().filter(|(_, _, p)| near(p, color, 12)).map(|(x, y, _)| (x, y)).collect()
}
