//! The one blend-radius rule of the exported programs ([`blend_radius`]): a waypoint's blend
//! radius is never more than [`BLEND_SHARE`] of the shorter of its two neighbouring moves, so
//! two blends can never overlap ("Blends cannot overlap", PolyScope manual; an overlapping
//! blend makes the controller skip the move, URScript manual, `movej`): on any move between
//! two waypoints the radii sum to at most `2 · BLEND_SHARE` = 0.9 of its length.

/// The largest share of the shorter neighbouring move a blend radius may take.
pub const BLEND_SHARE: f64 = 0.45;

/// The blend radius (m) at a waypoint that wants `want_m`, reached by a move of `len_in_m`
/// and left by one of `len_out_m` (straight-line TCP distances, m): at most `want_m` and at
/// most [`BLEND_SHARE`] of the shorter move; 0 for anything not a finite positive length.
pub fn blend_radius(want_m: f64, len_in_m: f64, len_out_m: f64) -> f64 {
    let ok = |x: f64| x.is_finite() && x > 0.0;
    if !(ok(want_m) && ok(len_in_m) && ok(len_out_m)) {
        return 0.0;
    }
    want_m.min(BLEND_SHARE * len_in_m.min(len_out_m))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn two_overlapping_blends_are_impossible(
            points in prop::collection::vec(
                (-0.5f64..0.5, -0.5f64..0.5, -0.5f64..0.5), 3..40),
            wants in prop::collection::vec(0.0f64..0.01, 40),
            tiny in prop::collection::vec(prop::bool::ANY, 40),
        ) {
            // waypoints with some moves shrunk to a few micrometres
            let mut pts: Vec<[f64; 3]> = Vec::new();
            for (k, p) in points.iter().enumerate() {
                let p = [p.0, p.1, p.2];
                let p = match pts.last() {
                    Some(l) if tiny[k] => [l[0] + p[0] * 1e-5, l[1] + p[1] * 1e-5, l[2]],
                    _ => p,
                };
                pts.push(p);
            }
            let len = |a: &[f64; 3], b: &[f64; 3]| {
                ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
            };
            let n = pts.len();
            let r: Vec<f64> = (0..n)
                .map(|k| {
                    if k == 0 || k + 1 == n {
                        0.0
                    } else {
                        blend_radius(wants[k], len(&pts[k - 1], &pts[k]), len(&pts[k], &pts[k + 1]))
                    }
                })
                .collect();
            for k in 0..n - 1 {
                let l = len(&pts[k], &pts[k + 1]);
                prop_assert!(r[k] >= 0.0 && r[k] <= wants[k].max(0.0));
                prop_assert!(r[k] + r[k + 1] <= 0.9 * l + 1e-15, "{} + {} on {l}", r[k], r[k + 1]);
                prop_assert!(r[k] + r[k + 1] < l || l == 0.0);
            }
        }
    }

    #[test]
    fn degenerate_lengths_give_no_blend() {
        assert_eq!(blend_radius(0.002, 0.0, 1.0), 0.0);
        assert_eq!(blend_radius(0.002, f64::NAN, 1.0), 0.0);
        assert_eq!(blend_radius(-1.0, 1.0, 1.0), 0.0);
        assert!((blend_radius(0.002, 1.0, 0.001) - 0.00045).abs() < 1e-15);
        assert_eq!(blend_radius(0.002, 1.0, 1.0), 0.002);
    }
}
