//! Colour spaces: sRGB (8-bit) and CIELAB (D65), the distances the planner uses, and colours
//! as pen files write them (`#rrggbb`, `#rgb`, `rgb(r, g, b)` or a CSS name).

/// A colour in CIELAB (L in [0, 100]).
pub type Lab = [f32; 3];

fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.040_45 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

fn lab_f(t: f32) -> f32 {
    const DELTA: f32 = 6.0 / 29.0;
    if t > DELTA * DELTA * DELTA {
        t.cbrt()
    } else {
        t / (3.0 * DELTA * DELTA) + 4.0 / 29.0
    }
}

fn linear_to_lab(r: f32, g: f32, b: f32) -> Lab {
    let x = 0.412_456_4 * r + 0.357_576_1 * g + 0.180_437_5 * b;
    let y = 0.212_672_9 * r + 0.715_152_2 * g + 0.072_175 * b;
    let z = 0.019_333_9 * r + 0.119_192 * g + 0.950_304_1 * b;
    let (fx, fy, fz) = (lab_f(x / 0.950_47), lab_f(y), lab_f(z / 1.088_83));
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

/// sRGB → CIELAB under D65.
pub fn rgb_to_lab(rgb: [u8; 3]) -> Lab {
    let [r, g, b] = rgb.map(|c| srgb_to_linear(f32::from(c) / 255.0));
    linear_to_lab(r, g, b)
}

/// Converts a whole RGB image (3 bytes a pixel) to CIELAB, linearising through a 256-entry table.
pub fn image_to_lab(rgb: &[u8]) -> Vec<Lab> {
    let lin: Vec<f32> = (0..=255u8)
        .map(|c| srgb_to_linear(f32::from(c) / 255.0))
        .collect();
    rgb.chunks_exact(3)
        .map(|p| {
            linear_to_lab(
                lin[usize::from(p[0])],
                lin[usize::from(p[1])],
                lin[usize::from(p[2])],
            )
        })
        .collect()
}

/// Squared Euclidean distance of two 3-vectors.
pub fn dist2(a: [f32; 3], b: [f32; 3]) -> f32 {
    let (d0, d1, d2) = (a[0] - b[0], a[1] - b[1], a[2] - b[2]);
    d0 * d0 + d1 * d1 + d2 * d2
}

/// Squared RGB distance of two 8-bit colours.
pub fn rgb_dist2(a: [u8; 3], b: [u8; 3]) -> i32 {
    let d = |i: usize| i32::from(a[i]) - i32::from(b[i]);
    d(0) * d(0) + d(1) * d(1) + d(2) * d(2)
}

/// 8-bit RGB as floats.
pub fn rgb_f32(c: [u8; 3]) -> [f32; 3] {
    c.map(f32::from)
}

/// Rounds float RGB to 8 bits.
pub fn rgb_u8(c: [f32; 3]) -> [u8; 3] {
    c.map(|v| v.round().clamp(0.0, 255.0) as u8)
}

/// A colour as pen files and vpype's pen configurations write it — `#rrggbb`, `#rgb`,
/// `rgb(r, g, b)` (0–255 each) or a CSS colour name (`black`, `salmon`; CSS `green` is
/// #008000), any case, surrounding spaces ignored — or `None`.
pub fn parse_color(text: &str) -> Option<[u8; 3]> {
    let t = text.trim().to_ascii_lowercase();
    if let Some(hex) = t.strip_prefix('#') {
        let digits: Vec<u8> = hex
            .chars()
            .map(|c| c.to_digit(16).map(|d| d as u8))
            .collect::<Option<_>>()?;
        return match digits[..] {
            [r, g, b] => Some([r * 17, g * 17, b * 17]),
            [r1, r0, g1, g0, b1, b0] => Some([r1 * 16 + r0, g1 * 16 + g0, b1 * 16 + b0]),
            _ => None,
        };
    }
    if let Some(inner) = t.strip_prefix("rgb(").and_then(|r| r.strip_suffix(')')) {
        let v: Vec<u8> = inner
            .split(',')
            .map(|c| c.trim().parse::<u8>().ok())
            .collect::<Option<_>>()?;
        return match v[..] {
            [r, g, b] => Some([r, g, b]),
            _ => None,
        };
    }
    crate::css_colors::css_color(&t)
}

/// `#rrggbb`.
pub fn hex(rgb: [u8; 3]) -> String {
    format!("#{:02x}{:02x}{:02x}", rgb[0], rgb[1], rgb[2])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colours_parse_as_css_writes_them() {
        assert_eq!(parse_color("#E03020"), Some([224, 48, 32]));
        assert_eq!(parse_color(" #e00 "), Some([238, 0, 0]));
        assert_eq!(parse_color("rgb(10, 20,30)"), Some([10, 20, 30]));
        assert_eq!(parse_color("green"), Some([0, 128, 0]));
        assert_eq!(parse_color("Salmon"), Some([250, 128, 114]));
        assert_eq!(parse_color("grey"), parse_color("gray"));
        assert_eq!(parse_color("rebeccapurple"), Some([102, 51, 153]));
        for bad in [
            "",
            "#",
            "#12345",
            "#ggg",
            "rgb(1,2)",
            "rgb(1,2,300)",
            "blurple",
            "#1234567",
        ] {
            assert_eq!(parse_color(bad), None, "{bad:?}");
        }
        assert_eq!(hex([224, 48, 32]), "#e03020");
        assert!(
            crate::css_colors::CSS_COLORS
                .windows(2)
                .all(|w| w[0].0 < w[1].0)
        );
    }

    #[test]
    fn lab_of_white_black_and_red() {
        let w = rgb_to_lab([255, 255, 255]);
        assert!(
            (w[0] - 100.0).abs() < 0.01 && w[1].abs() < 0.01 && w[2].abs() < 0.01,
            "{w:?}"
        );
        let k = rgb_to_lab([0, 0, 0]);
        assert!(k[0].abs() < 1e-4, "{k:?}");
        // Reference: sRGB red is L 53.24, a 80.09, b 67.20 (D65).
        let r = rgb_to_lab([255, 0, 0]);
        assert!(
            (r[0] - 53.24).abs() < 0.05 && (r[1] - 80.09).abs() < 0.1 && (r[2] - 67.20).abs() < 0.1,
            "{r:?}"
        );
    }

    #[test]
    fn image_conversion_matches_pixel_conversion() {
        let px = [12u8, 200, 77, 255, 1, 128];
        let lab = image_to_lab(&px);
        assert_eq!(lab[0], rgb_to_lab([12, 200, 77]));
        assert_eq!(lab[1], rgb_to_lab([255, 1, 128]));
    }
}
