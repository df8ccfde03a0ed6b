//! The comparison table: one row per order with the headline figures of its evaluation, as
//! JSON (serde) and as a markdown table.

use serde::Serialize;

use crate::comparison::Compared;

/// One row of the comparison table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    /// The variant's label.
    pub order: String,
    /// `silhouette_first.share` (higher: outlines earlier); `null` without things.
    pub silhouette_first: Option<f64>,
    /// `things_first.share` (higher: things earlier); `null` without things.
    pub things_first: Option<f64>,
    /// `raster_monotonicity.share` (lower: fewer scan-line steps).
    pub raster_monotonicity: Option<f64>,
    /// `locality.median_step`, canvas diagonals (lower: more local).
    pub median_step: f64,
    /// `locality.p90_step`, canvas diagonals.
    pub p90_step: f64,
    /// `progress.mae_area_over_blank` (lower: closer to the photo sooner).
    pub mae_area_over_blank: f64,
    /// The same inside the things' masks; `null` without things.
    pub things_mae_area_over_blank: Option<f64>,
    /// `robot.pen_up_travel_mm` (or px when no mm scale was given).
    pub pen_up_travel: f64,
    /// `"mm"` or `"px"`: the unit of `pen_up_travel`.
    pub pen_up_travel_unit: &'static str,
    pub color_changes: usize,
    pub overdraw_max: u32,
    pub final_mae: f64,
    pub final_ssim: f64,
    /// The finished painting's MAE inside / outside the things' masks; `null` without things.
    pub subject_mae: Option<f64>,
    pub background_mae: Option<f64>,
    /// `face.face_onset` (lower: the face is recognisable sooner); `null` when not measured,
    /// no face in the photo, or not found in the finished painting — `face` says which.
    pub face_onset: Option<f64>,
    /// The face onset's table cell ([`crate::evaluation::FaceOnset::cell`]).
    pub face: String,
}

impl Row {
    /// The row of one compared variant.
    pub fn of(c: &Compared) -> Self {
        let e = &c.evaluation;
        let (pen_up_travel, pen_up_travel_unit) = match e.robot.pen_up_travel_mm {
            Some(mm) => (mm, "mm"),
            None => (e.robot.pen_up_travel_px, "px"),
        };
        Self {
            order: c.variant.label.to_string(),
            silhouette_first: e.silhouette_first.share,
            things_first: e.things_first.share,
            raster_monotonicity: e.raster_monotonicity.share,
            median_step: e.locality.median_step,
            p90_step: e.locality.p90_step,
            mae_area_over_blank: e.progress.mae_area_over_blank,
            things_mae_area_over_blank: e.progress_things.as_ref().map(|p| p.mae_area_over_blank),
            pen_up_travel,
            pen_up_travel_unit,
            color_changes: e.robot.color_changes,
            overdraw_max: e.robot.overdraw_max,
            final_mae: e.final_mae,
            final_ssim: e.final_ssim,
            subject_mae: e.subject_mae,
            background_mae: e.background_mae,
            face_onset: e.face.face_onset,
            face: e.face.cell(),
        }
    }
}

/// The rows of a comparison, in its order.
pub fn rows(compared: &[Compared]) -> Vec<Row> {
    compared.iter().map(Row::of).collect()
}

fn cell(v: Option<f64>, digits: usize) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:.digits$}"),
        _ => "–".to_string(),
    }
}

/// The rows as a markdown table (one header line, one separator, one line per row).
pub fn markdown(rows: &[Row]) -> String {
    let unit = rows.first().map_or("mm", |r| r.pen_up_travel_unit);
    let mut out = format!(
        "| order | silhouette-first | things-first | raster monotonicity | median step | p90 step | MAE area ÷ blank | things MAE area ÷ blank | pen-up travel ({unit}) | colour changes | overdraw max | final MAE | final SSIM | subject MAE | background MAE | face onset |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n"
    );
    for r in rows {
        out.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            r.order,
            cell(r.silhouette_first, 2),
            cell(r.things_first, 2),
            cell(r.raster_monotonicity, 2),
            cell(Some(r.median_step), 3),
            cell(Some(r.p90_step), 3),
            cell(Some(r.mae_area_over_blank), 3),
            cell(r.things_mae_area_over_blank, 3),
            cell(Some(r.pen_up_travel), 0),
            r.color_changes,
            r.overdraw_max,
            cell(Some(r.final_mae), 2),
            cell(Some(r.final_ssim), 4),
            cell(r.subject_mae, 2),
            cell(r.background_mae, 2),
            r.face,
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn markdown_has_a_line_per_row_and_dashes_for_missing_figures() {
        let row = Row {
            order: "layered".into(),
            silhouette_first: Some(1.333),
            things_first: None,
            raster_monotonicity: Some(0.25),
            median_step: 0.0341,
            p90_step: 0.2,
            mae_area_over_blank: 0.6,
            things_mae_area_over_blank: None,
            pen_up_travel: 1234.4,
            pen_up_travel_unit: "mm",
            color_changes: 7,
            overdraw_max: 9,
            final_mae: 23.28,
            final_ssim: 0.4012,
            subject_mae: Some(19.1),
            background_mae: None,
            face_onset: Some(0.33),
            face: "0.33".into(),
        };
        let md = markdown(&[row.clone(), row]);
        let lines: Vec<&str> = md.lines().collect();
        assert_eq!(lines.len(), 4);
        assert!(lines[0].contains("pen-up travel (mm)"));
        assert_eq!(
            lines[2],
            "| layered | 1.33 | – | 0.25 | 0.034 | 0.200 | 0.600 | – | 1234 | 7 | 9 | 23.28 | 0.4012 | 19.10 | – | 0.33 |"
        );
    }
}
