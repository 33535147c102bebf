//! SVG drawing of a model pose in two orthographic views (top: x-y, side: y-z).

use exo_models::PoseFrame;
use std::fmt::Write as _;

const PANEL: f64 = 420.0;
const MARGIN: f64 = 40.0;

fn colour(frame: &PoseFrame) -> &'static str {
    if frame.marker {
        "#999999"
    } else if frame.name.starts_with("Exo") {
        "#e3701a"
    } else {
        "#1f5fa8"
    }
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Renders `frames` as an SVG document with a title line; marker frames (the hand's virtual
/// load points) are drawn only if `markers` is set.
pub fn pose_svg(title: &str, frames: &[PoseFrame], markers: bool) -> String {
    let shown = |f: &PoseFrame| markers || !f.marker;
    // Views: (horizontal axis, vertical axis, label). Millimetres, one scale for both views.
    let views: [(usize, usize, &str); 2] = [
        (0, 1, "top view (x right, y up)"),
        (1, 2, "side view (y right, z up)"),
    ];
    let mm = |v: f64| v * 1000.0;
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for f in frames.iter().filter(|f| shown(f)) {
        for a in 0..3 {
            lo[a] = lo[a].min(mm(f.position[a]));
            hi[a] = hi[a].max(mm(f.position[a]));
        }
    }
    let span = (0..3).map(|a| hi[a] - lo[a]).fold(1.0, f64::max);
    let scale = (PANEL - 2.0 * MARGIN) / span;
    let width = 2.0 * PANEL;
    let height = PANEL + 40.0;
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="sans-serif">"#
    );
    let _ = writeln!(s, r##"<rect width="100%" height="100%" fill="#ffffff"/>"##);
    let _ = writeln!(
        s,
        r#"<text x="10" y="22" font-size="15">{}</text>"#,
        escape(title)
    );
    for (v, (h, vert, label)) in views.iter().enumerate() {
        let x0 = v as f64 * PANEL;
        let px = |f: &PoseFrame| {
            let cx = (hi[*h] + lo[*h]) / 2.0;
            let cy = (hi[*vert] + lo[*vert]) / 2.0;
            (
                x0 + PANEL / 2.0 + (mm(f.position[*h]) - cx) * scale,
                40.0 + PANEL / 2.0 - (mm(f.position[*vert]) - cy) * scale,
            )
        };
        let _ = writeln!(
            s,
            r##"<rect x="{}" y="40" width="{}" height="{}" fill="none" stroke="#cccccc"/>"##,
            x0 + 5.0,
            PANEL - 10.0,
            PANEL - 10.0
        );
        let _ = writeln!(
            s,
            r##"<text x="{}" y="58" font-size="12" fill="#555555">{label}</text>"##,
            x0 + 12.0
        );
        for (k, f) in frames.iter().enumerate().skip(1) {
            let p = &frames[f.parent];
            if !shown(f)
                || f.parent == 0
                || (f.position - p.position).norm() < 1e-9
                || k == f.parent
            {
                continue;
            }
            let ((x1, y1), (x2, y2)) = (px(p), px(f));
            // A link is solid; the offset to a body's centre of mass is dashed.
            let style = if f.body.is_some() {
                r#"stroke-width="1" stroke-dasharray="3,2""#
            } else {
                r#"stroke-width="2""#
            };
            let _ = writeln!(
                s,
                r#"<line x1="{x1:.1}" y1="{y1:.1}" x2="{x2:.1}" y2="{y2:.1}" stroke="{}" {style}/>"#,
                colour(f)
            );
        }
        for f in frames.iter().skip(1).filter(|f| shown(f)) {
            let (x, y) = px(f);
            let r = if f.body.is_some() { 4.5 } else { 2.5 };
            let _ = writeln!(
                s,
                r#"<circle cx="{x:.1}" cy="{y:.1}" r="{r}" fill="{}"><title>{}</title></circle>"#,
                colour(f),
                escape(&f.name)
            );
            let label = match (&f.body, f.parent) {
                (Some(body), _) => Some(body.as_str()),
                (None, 0) => Some("forearm (fixed)"),
                _ => None,
            };
            if let Some(label) = label {
                let _ = writeln!(
                    s,
                    r#"<text x="{:.1}" y="{:.1}" font-size="11">{}</text>"#,
                    x + 6.0,
                    y - 6.0,
                    escape(label)
                );
            }
        }
    }
    let _ = writeln!(
        s,
        r##"<text x="10" y="{}" font-size="11" fill="#555555">blue: forearm and hand; orange: TAWE exoskeleton; grey: markers; large dots: body centres of mass (dashed: offset from the joint); scale {:.2} px/mm</text>"##,
        height - 10.0,
        scale
    );
    s.push_str("</svg>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn draws_points_lines_and_labels() {
        let f = |name: &str, parent, x: f64, body: Option<&str>| PoseFrame {
            name: name.into(),
            parent,
            position: Vector3::new(x, 0.5 * x, 0.1),
            body: body.map(String::from),
            marker: false,
        };
        let frames = vec![
            f("WORLD", 0, 0.0, None),
            f("a", 0, 0.1, None),
            f("b<", 1, 0.2, Some("hand")),
        ];
        let mut frames = frames;
        frames.push(PoseFrame {
            marker: true,
            ..f("m", 2, 0.3, None)
        });
        let svg = pose_svg("test", &frames, false);
        assert!(svg.starts_with("<svg"));
        assert_eq!(svg.matches("<line").count(), 2, "one link per view");
        assert_eq!(svg.matches("<circle").count(), 4);
        assert!(svg.contains("forearm (fixed)"));
        let with_markers = pose_svg("test", &frames, true);
        assert_eq!(with_markers.matches("<circle").count(), 6);
        assert!(svg.contains(">hand</text>") && svg.contains("b&lt;"));
    }
}
