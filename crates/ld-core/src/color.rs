//! Colour spaces: sRGB (8-bit) and CIELAB (D65), the distances the planner uses, the
//! CIEDE2000 colour difference ([`ciede2000`], how far a measured pen is from its file's
//! colour), and colours as pen files write them (`#rrggbb`, `#rgb`, `rgb(r, g, b)` or a CSS
//! name).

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

/// The CIEDE2000 colour difference ΔE00 of two CIELAB colours (kL = kC = kH = 1), as
/// G. Sharma, W. Wu and E. N. Dalal, "The CIEDE2000 color-difference formula: implementation
/// notes, supplementary test data, and mathematical observations", Color Research &
/// Application 30(1), 2005, write it out (their equations 2–22): hue angles in [0°, 360°), a
/// hue of 0 where the chroma is 0, the mean hue and the hue difference taken the short way
/// round. About 1 is a just-noticeable difference.
pub fn ciede2000(lab1: [f64; 3], lab2: [f64; 3]) -> f64 {
    use std::f64::consts::PI;
    let deg = |r: f64| r * 180.0 / PI;
    let rad = |d: f64| d * PI / 180.0;
    let [l1, a1, b1] = lab1;
    let [l2, a2, b2] = lab2;
    let c_mean = (a1.hypot(b1) + a2.hypot(b2)) / 2.0;
    let c7 = c_mean.powi(7);
    let g = 0.5 * (1.0 - (c7 / (c7 + 25f64.powi(7))).sqrt());
    let (a1p, a2p) = ((1.0 + g) * a1, (1.0 + g) * a2);
    let (c1p, c2p) = (a1p.hypot(b1), a2p.hypot(b2));
    let hue = |b: f64, ap: f64| {
        if b == 0.0 && ap == 0.0 {
            0.0
        } else {
            deg(b.atan2(ap)).rem_euclid(360.0)
        }
    };
    let (h1p, h2p) = (hue(b1, a1p), hue(b2, a2p));
    let dl = l2 - l1;
    let dc = c2p - c1p;
    let chroma_product = c1p * c2p;
    let dh_angle = if chroma_product == 0.0 {
        0.0
    } else {
        let d = h2p - h1p;
        if d > 180.0 {
            d - 360.0
        } else if d < -180.0 {
            d + 360.0
        } else {
            d
        }
    };
    let dh = 2.0 * chroma_product.sqrt() * (rad(dh_angle) / 2.0).sin();
    let l_mean = (l1 + l2) / 2.0;
    let cp_mean = (c1p + c2p) / 2.0;
    let h_mean = if chroma_product == 0.0 {
        h1p + h2p
    } else if (h1p - h2p).abs() <= 180.0 {
        (h1p + h2p) / 2.0
    } else if h1p + h2p < 360.0 {
        (h1p + h2p + 360.0) / 2.0
    } else {
        (h1p + h2p - 360.0) / 2.0
    };
    let t = 1.0 - 0.17 * rad(h_mean - 30.0).cos()
        + 0.24 * rad(2.0 * h_mean).cos()
        + 0.32 * rad(3.0 * h_mean + 6.0).cos()
        - 0.20 * rad(4.0 * h_mean - 63.0).cos();
    let d_theta = 30.0 * (-((h_mean - 275.0) / 25.0).powi(2)).exp();
    let cp7 = cp_mean.powi(7);
    let r_c = 2.0 * (cp7 / (cp7 + 25f64.powi(7))).sqrt();
    let l50 = (l_mean - 50.0).powi(2);
    let s_l = 1.0 + 0.015 * l50 / (20.0 + l50).sqrt();
    let s_c = 1.0 + 0.045 * cp_mean;
    let s_h = 1.0 + 0.015 * cp_mean * t;
    let r_t = -(rad(2.0 * d_theta)).sin() * r_c;
    let (tl, tc, th) = (dl / s_l, dc / s_c, dh / s_h);
    (tl * tl + tc * tc + th * th + r_t * tc * th).sqrt()
}

/// ΔE00 ([`ciede2000`]) of two 8-bit sRGB colours.
pub fn rgb_delta_e00(a: [u8; 3], b: [u8; 3]) -> f64 {
    let lab = |c: [u8; 3]| rgb_to_lab(c).map(f64::from);
    ciede2000(lab(a), lab(b))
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

    /// Sharma, Wu and Dalal's 34 test pairs (their table 1): L, a, b of each colour and ΔE00.
    const SHARMA_PAIRS: [[f64; 7]; 34] = [
        [50.0, 2.6772, -79.7751, 50.0, 0.0, -82.7485, 2.0425],
        [50.0, 3.1571, -77.2803, 50.0, 0.0, -82.7485, 2.8615],
        [50.0, 2.8361, -74.0200, 50.0, 0.0, -82.7485, 3.4412],
        [50.0, -1.3802, -84.2814, 50.0, 0.0, -82.7485, 1.0000],
        [50.0, -1.1848, -84.8006, 50.0, 0.0, -82.7485, 1.0000],
        [50.0, -0.9009, -85.5211, 50.0, 0.0, -82.7485, 1.0000],
        [50.0, 0.0, 0.0, 50.0, -1.0, 2.0, 2.3669],
        [50.0, -1.0, 2.0, 50.0, 0.0, 0.0, 2.3669],
        [50.0, 2.49, -0.001, 50.0, -2.49, 0.0009, 7.1792],
        [50.0, 2.49, -0.001, 50.0, -2.49, 0.0010, 7.1792],
        [50.0, 2.49, -0.001, 50.0, -2.49, 0.0011, 7.2195],
        [50.0, 2.49, -0.001, 50.0, -2.49, 0.0012, 7.2195],
        [50.0, -0.001, 2.49, 50.0, 0.0009, -2.49, 4.8045],
        [50.0, -0.001, 2.49, 50.0, 0.0010, -2.49, 4.8045],
        [50.0, -0.001, 2.49, 50.0, 0.0011, -2.49, 4.7461],
        [50.0, 2.5, 0.0, 50.0, 0.0, -2.5, 4.3065],
        [50.0, 2.5, 0.0, 73.0, 25.0, -18.0, 27.1492],
        [50.0, 2.5, 0.0, 61.0, -5.0, 29.0, 22.8977],
        [50.0, 2.5, 0.0, 56.0, -27.0, -3.0, 31.9030],
        [50.0, 2.5, 0.0, 58.0, 24.0, 15.0, 19.4535],
        [50.0, 2.5, 0.0, 50.0, 3.1736, 0.5854, 1.0000],
        [50.0, 2.5, 0.0, 50.0, 3.2972, 0.0, 1.0000],
        [50.0, 2.5, 0.0, 50.0, 1.8634, 0.5757, 1.0000],
        [50.0, 2.5, 0.0, 50.0, 3.2592, 0.3350, 1.0000],
        [
            60.2574, -34.0099, 36.2677, 60.4626, -34.1751, 39.4387, 1.2644,
        ],
        [
            63.0109, -31.0961, -5.8663, 62.8187, -29.7946, -4.0864, 1.2630,
        ],
        [61.2901, 3.7196, -5.3901, 61.4292, 2.2480, -4.9620, 1.8731],
        [35.0831, -44.1164, 3.7933, 35.0232, -40.0716, 1.5901, 1.8645],
        [
            22.7233, 20.0904, -46.6940, 23.0331, 14.9730, -42.5619, 2.0373,
        ],
        [36.4612, 47.8580, 18.3852, 36.2715, 50.5065, 21.2231, 1.4146],
        [90.8027, -2.0831, 1.4410, 91.1528, -1.6435, 0.0447, 1.4441],
        [90.9257, -0.5406, -0.9208, 88.6381, -0.8985, -0.7239, 1.5381],
        [6.7747, -0.2908, -2.4247, 5.8714, -0.0985, -2.2286, 0.6377],
        [2.0776, 0.0795, -1.1350, 0.9033, -0.0636, -0.5514, 0.9082],
    ];

    #[test]
    fn ciede2000_gives_sharmas_published_differences() {
        for (i, p) in SHARMA_PAIRS.iter().enumerate() {
            let (a, b) = ([p[0], p[1], p[2]], [p[3], p[4], p[5]]);
            for (got, order) in [(ciede2000(a, b), "1→2"), (ciede2000(b, a), "2→1")] {
                assert!(
                    (got - p[6]).abs() < 1e-4,
                    "pair {} ({order}): ΔE00 {got:.5}, published {}",
                    i + 1,
                    p[6]
                );
            }
        }
        assert_eq!(rgb_delta_e00([12, 34, 56], [12, 34, 56]), 0.0);
        assert!(rgb_delta_e00([255, 255, 255], [0, 0, 0]) > 99.0);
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
