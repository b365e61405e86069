//! The figures of a cycle (here the built-in guess's, drawn as if it were a result) exist as
//! PNG and SVG with their text drawn, and no temporary file is left behind.

use gaitpred::model::paper_model;
use gaitpred::predict::{builtin_guess, PredictOptions};
use gaitpred::results::{derive, FullCycle};

#[test]
fn every_figure_is_written_as_png_and_svg() {
    let model = paper_model(9.81).unwrap();
    let g = builtin_guess(&model, &PredictOptions::default()).unwrap();
    let n = g.states.len();
    let cycle = FullCycle {
        duration_s: 2.0 * g.duration,
        times: (0..n)
            .map(|k| g.duration * k as f64 / (n - 1) as f64)
            .collect(),
        states: g.states.clone(),
        controls: g.controls.clone(),
        speed_m_s: 1.1,
        rotated_by: 0,
        periodic: false,
        layout: model.layout().clone(),
    };
    let d = derive(&model, &cycle);
    let dir = std::env::temp_dir().join(format!("gaitpred-plot-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    gaitpred_plot::save_all(&model, &dir, &cycle, &d, None).unwrap();
    for stem in [
        "excitations",
        "elongations",
        "joint_angles",
        "grf",
        "joint_moments",
        "stick_figures",
    ] {
        let png = std::fs::read(dir.join(format!("{stem}.png"))).unwrap();
        assert!(
            png.len() > 10_000 && png.starts_with(b"\x89PNG"),
            "{stem}.png"
        );
        let svg = std::fs::read_to_string(dir.join(format!("{stem}.svg"))).unwrap();
        assert!(svg.contains("<svg") && svg.contains("<text"), "{stem}.svg");
    }
    for e in std::fs::read_dir(&dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().to_string();
        assert!(!name.contains("partial"), "left {name}");
    }
    // report.html: self-contained, every figure inlined, one animation frame per row.
    let summary = serde_json::json!({"status": "converged", "objective": 0.0113,
        "warnings": ["a <warning> & more"], "physics": {"mean_vertical_grf_bw": 1.0}});
    gaitpred_plot::save_report(&model, &dir, "test <run>", &cycle, &summary).unwrap();
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert_eq!(html.matches("<figure class=\"fig\"").count(), 6);
    assert!(html.contains("<canvas id=\"player\"") && html.contains("id=\"slider\""));
    assert!(html.contains("test &lt;run&gt;") && html.contains("a &lt;warning&gt; &amp; more"));
    // Nothing is loaded from elsewhere (the inlined SVGs only declare their XML namespace).
    for external in [
        "src=\"http",
        "href=\"http",
        "src=\"//",
        "url(http",
        "@import",
    ] {
        assert!(!html.contains(external), "{external}");
    }
    let frames_json = html
        .split("<script id=\"frames\" type=\"application/json\">")
        .nth(1)
        .and_then(|t| t.split("</script>").next())
        .unwrap();
    let frames: serde_json::Value = serde_json::from_str(frames_json).unwrap();
    assert_eq!(frames.as_array().unwrap().len(), n);
    let _ = std::fs::remove_dir_all(&dir);
}
