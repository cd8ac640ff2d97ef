//! The diagnosis as one self-contained HTML page (`rotormix diagnose --out DIR` writes it as
//! `DIR/report.html`): inline CSS, plots embedded as inline SVG, no scripts and no external
//! resources, so it opens the same anywhere and can be mailed as one file.
//!
//! Sections: verdict; per-channel noise and held-out RMS; where the residual departs; findings
//! with their parameters, evidence and plot; unexplained and confounded items; residual and
//! re-simulation plots; the corrected model (TOML); ignored columns, assumptions and notes.

use super::plots::{Plot, PlotKind};
use super::report::{param_text, windows_text};
use super::Diagnosis;
use crate::report::{Report, Verdict};
use std::fmt::Write as _;

/// What the page shows besides the diagnosis itself.
#[derive(Clone, Copy, Debug)]
pub struct Page<'a> {
    /// The spec report of the diagnosis (names, parameters and uncertainties as in the JSON).
    pub report: &'a Report,
    /// The diagnosis (located departures, re-simulation, notes).
    pub diagnosis: &'a Diagnosis,
    /// The corrected model as TOML text.
    pub corrected_toml: &'a str,
    /// The plots ([`super::plots::all`]).
    pub plots: &'a [Plot],
    /// One line on the recording, e.g. `15000 rows over 60.0 s, 4 rotors`.
    pub recording_summary: &'a str,
    /// What was assumed to build the nominal model (empty when it was given).
    pub assumptions: &'a [String],
}

/// Escapes text for HTML element content and attribute values.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// An SVG document ready to inline in HTML: the XML declaration removed.
fn inline_svg(svg: &str) -> &str {
    let s = svg.trim_start();
    if s.starts_with("<?xml") {
        s.find("?>").map_or(s, |k| s[k + 2..].trim_start())
    } else {
        s
    }
}

const CSS: &str = "
body{font-family:system-ui,-apple-system,'Segoe UI','DejaVu Sans',sans-serif;margin:0;background:#f4f5f7;color:#1d2330;line-height:1.45}
main{max-width:1080px;margin:0 auto;padding:24px 28px 48px}
header{background:#1d2330;color:#fff;padding:20px 28px}
header h1{margin:0;font-size:1.45em;font-weight:600}
header p{margin:4px 0 0;color:#c9cfdb;font-size:.95em}
h2{font-size:1.2em;margin:30px 0 10px;border-bottom:2px solid #d9dde5;padding-bottom:4px}
h3{font-size:1.05em;margin:0 0 6px}
.verdict{display:inline-block;padding:6px 16px;border-radius:6px;font-weight:700;font-size:1.15em;letter-spacing:.04em;text-transform:uppercase}
.verdict.consistent{background:#d9f2df;color:#17612d}
.verdict.mismatch{background:#fde2d6;color:#9a2f07}
.lead{font-size:1.05em;margin:10px 0 0}
table{border-collapse:collapse;background:#fff;margin:6px 0;font-size:.93em}
th,td{padding:5px 12px;border-bottom:1px solid #e3e6ec;text-align:right}
th{background:#eef0f4;font-weight:600}
td:first-child,th:first-child{text-align:left}
.card{background:#fff;border:1px solid #dde1e8;border-radius:8px;padding:14px 18px;margin:12px 0}
.card.finding{border-left:5px solid #e66e00}
.card.unexplained{border-left:5px solid #d62728}
.card.confounded{border-left:5px solid #7f5fbf}
.meta{color:#566074;font-size:.92em;margin:2px 0 8px}
.better{color:#17612d;font-weight:600}
.worse{color:#9a2f07;font-weight:600}
code,pre{font-family:'DejaVu Sans Mono',Menlo,Consolas,monospace;font-size:.88em}
pre{background:#fff;border:1px solid #dde1e8;border-radius:6px;padding:12px;overflow-x:auto}
figure{margin:12px 0;background:#fff;border:1px solid #dde1e8;border-radius:8px;padding:10px}
figure svg{max-width:100%;height:auto;display:block;margin:0 auto}
figcaption{color:#566074;font-size:.9em;margin-top:6px}
ul{margin:4px 0;padding-left:22px}
.none{color:#566074;font-style:italic}
footer{color:#8a93a5;font-size:.85em;margin-top:36px}
";

/// The whole page.
pub fn render(p: &Page<'_>) -> String {
    let r = p.report;
    let d = p.diagnosis;
    let mut h = String::new();
    let verdict = match r.verdict {
        Verdict::Consistent => "consistent",
        Verdict::Mismatch => "mismatch",
    };
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<meta name=\"viewport\" \
         content=\"width=device-width, initial-scale=1\">\n<title>rotormix diagnosis: {} — {verdict}</title>\n<style>{CSS}</style>\n</head>\n<body>\n",
        escape(&r.recording)
    );
    let _ = write!(
        h,
        "<header><h1>rotormix diagnosis</h1><p>recording <code>{}</code> ({}) against model <code>{}</code></p></header>\n<main>\n",
        escape(&r.recording),
        escape(p.recording_summary),
        escape(&r.model)
    );
    // Verdict.
    let _ = writeln!(h, "<section id=\"verdict\"><h2>Verdict</h2><span class=\"verdict {verdict}\" id=\"verdict-value\">{verdict}</span>");
    let _ = writeln!(h, "<p class=\"lead\">{}</p></section>", escape(&lead(r)));
    channels(&mut h, r);
    located(&mut h, d);
    findings(&mut h, r, d, p.plots);
    unexplained_and_confounded(&mut h, r);
    screening(&mut h, d);
    for plot in p.plots.iter().filter(|x| x.kind == PlotKind::Residuals) {
        let _ = write!(h, "<section id=\"residuals\"><h2>Residuals over time</h2>");
        figure(&mut h, plot);
        h.push_str("</section>\n");
    }
    resimulation(&mut h, d, p.plots);
    let _ = writeln!(
        h,
        "<section id=\"corrected-model\"><h2>Corrected model</h2><p class=\"meta\">The nominal model plus the findings' \
         <code>[effects.*]</code> tables; the simulator flies it as it is.</p><pre>{}</pre></section>",
        escape(p.corrected_toml)
    );
    list_section(&mut h, "ignored-columns", "Ignored columns", &r.ignored_columns, "none");
    list_section(
        &mut h,
        "assumptions",
        "Assumed for the nominal model",
        p.assumptions,
        "nothing (the model was given)",
    );
    list_section(&mut h, "notes", "Notes", &d.notes, "none");
    let _ = write!(
        h,
        "<footer>Written by rotormix {} (<code>rotormix diagnose</code>); report format <code>{}</code>.</footer>\n</main>\n</body>\n</html>\n",
        env!("CARGO_PKG_VERSION"),
        escape(&r.format)
    );
    h
}

fn lead(r: &Report) -> String {
    let n = |k: usize, one: &str, many: &str| format!("{k} {}", if k == 1 { one } else { many });
    if r.verdict == Verdict::Consistent
        && r.unexplained.is_empty()
        && r.confounded.is_empty()
        && r.discovered.is_empty()
    {
        return "The recording matches the model: no effect explains a significant part of the residual, and nothing \
                departs from the noise floor unexplained."
            .into();
    }
    let mut parts = vec![n(r.findings.len(), "finding", "findings")];
    parts.push(format!("{} outside the catalogue", n(r.discovered.len(), "discovered channel", "discovered channels")));
    parts.push(format!("{} unexplained", n(r.unexplained.len(), "departure", "departures")));
    parts.push(format!("{} confounded", n(r.confounded.len(), "pair", "pairs")));
    let names: Vec<&str> = r.findings.iter().map(|f| f.effect.as_str()).collect();
    let mut s = parts.join(", ");
    if !names.is_empty() {
        s += &format!(": the model leaves out {}", names.join(", "));
    }
    s + "."
}

fn channels(h: &mut String, r: &Report) {
    h.push_str(
        "<section id=\"channels\"><h2>Residual per channel</h2><p class=\"meta\">RMS of measured minus predicted, on data \
         the fit did not use (blocked cross-validation), against the estimated noise floor.</p>\n<table>\
         <tr><th>channel</th><th>noise</th><th>rms before</th><th>rms after</th><th>change</th></tr>\n",
    );
    for name in crate::report::CHANNELS {
        let Some(c) = r.channels.get(name) else { continue };
        let ch = super::Channel::ALL.iter().find(|c| c.name() == name).expect("spec channel");
        let change = if c.rms_before > 0.0 { (100.0 * (c.rms_after / c.rms_before - 1.0)).round() + 0.0 } else { 0.0 };
        let class = if change < -5.0 {
            "better"
        } else if change > 5.0 {
            "worse"
        } else {
            ""
        };
        let _ = writeln!(
            h,
            "<tr><td><code>{name}</code> [{}]</td><td>{:.4}</td><td>{:.4}</td><td>{:.4}</td><td class=\"{class}\">{change:+.0} %</td></tr>",
            ch.unit(),
            c.noise,
            c.rms_before,
            c.rms_after
        );
    }
    h.push_str("</table></section>\n");
}

fn located(h: &mut String, d: &Diagnosis) {
    h.push_str("<section id=\"located\"><h2>What differs and where</h2>\n");
    if d.located.groups.is_empty() {
        h.push_str("<p class=\"none\">No channel departs from its noise floor with the nominal model.</p>");
    } else {
        h.push_str("<ul>");
        for g in &d.located.groups {
            let chans: Vec<&str> = g.channels.iter().map(|c| c.name()).collect();
            let _ = write!(
                h,
                "<li>{} <span class=\"meta\">({}; windows {})</span></li>",
                escape(&g.summary),
                escape(&chans.join(", ")),
                escape(&windows_text(&Some(g.windows.clone()), 6))
            );
        }
        h.push_str("</ul>");
    }
    h.push_str("</section>\n");
}

fn findings(h: &mut String, r: &Report, d: &Diagnosis, plots: &[Plot]) {
    h.push_str("<section id=\"findings\"><h2>Findings</h2>\n");
    if r.findings.is_empty() {
        h.push_str(
            "<p class=\"none\">No finding: no effect of the catalogue explains a significant part of the residual.</p>",
        );
    }
    for (i, f) in r.findings.iter().enumerate() {
        let _ = write!(
            h,
            "<div class=\"card finding\" id=\"finding-{}\"><h3>{}. <code class=\"effect\">{}</code></h3>\n<p>{}</p>\n\
             <p class=\"meta\">explains {:.0} % of the {} residual variance in {}{}; windows: {}</p>\n",
            i + 1,
            i + 1,
            escape(&f.effect),
            escape(&f.summary),
            100.0 * f.explains,
            f.share_measured().0,
            escape(&f.channels.join(", ")),
            f.share_measured().1,
            escape(&windows_text(&f.windows, 6))
        );
        h.push_str("<table><tr><th>parameter</th><th>fitted ± 1σ</th><th>unit</th></tr>");
        for (k, v) in &f.parameters {
            let _ = write!(
                h,
                "<tr><td><code>{}</code></td><td>{}</td><td>{}</td></tr>",
                escape(k),
                escape(&param_text(v, f.uncertainty.get(k))),
                f.unit(k)
            );
        }
        h.push_str("</table>\n");
        // Plots are indexed by the diagnosis's finding order, the report's by `explains`: match
        // them by effect (one finding per effect).
        let kind = f.kind();
        let same = |k: &PlotKind| matches!(k, PlotKind::Finding(j) if d.findings.get(*j).is_some_and(|x| Some(x.effect.kind()) == kind));
        if let Some(plot) = plots.iter().find(|p| same(&p.kind)) {
            figure(h, plot);
        }
        h.push_str("</div>\n");
    }
    h.push_str("</section>\n");
}

fn unexplained_and_confounded(h: &mut String, r: &Report) {
    if !r.discovered.is_empty() {
        h.push_str("<section id=\"discovered\"><h2>Discovered outside the catalogue</h2>\n");
        for x in &r.discovered {
            let _ = writeln!(
                h,
                "<div class=\"card unexplained\"><h3><code>{}</code></h3><p>{}</p><p class=\"meta\">{}</p></div>",
                escape(&x.channel),
                escape(&x.summary),
                escape(&x.interpretation)
            );
        }
        h.push_str("</section>\n");
    }
    h.push_str("<section id=\"unexplained\"><h2>Unexplained</h2>\n");
    if r.unexplained.is_empty() {
        h.push_str("<p class=\"none\">Nothing: after the correction no channel departs from its noise floor.</p>");
    }
    for u in &r.unexplained {
        let _ = writeln!(
            h,
            "<div class=\"card unexplained\"><p>{}</p><p class=\"meta\">channels {}; windows {}</p></div>",
            escape(&u.summary),
            escape(&u.channels.join(", ")),
            escape(&windows_text(&u.windows, 8))
        );
    }
    h.push_str("</section>\n<section id=\"confounded\"><h2>Confounded</h2>\n");
    if r.confounded.is_empty() {
        h.push_str("<p class=\"none\">No pair of hypotheses explains the data equally well.</p>");
    }
    for c in &r.confounded {
        let effects: Vec<String> = c.effects.iter().map(|e| format!("<code>{}</code>", escape(e))).collect();
        let _ = writeln!(
            h,
            "<div class=\"card confounded\"><h3>{}</h3><p>{}</p></div>",
            effects.join(" or "),
            escape(&c.summary)
        );
    }
    h.push_str("</section>\n");
}

/// Every hypothesis of the first round, scored against the nominal model, best first.
fn screening(h: &mut String, d: &Diagnosis) {
    if d.hypotheses.is_empty() {
        return;
    }
    h.push_str(
        "<section id=\"screening\"><h2>Hypotheses screened</h2><p class=\"meta\">Each hypothesis of the \
         catalogue fitted alone to the nominal model's residual; held-out gain (whitened, over the correlation \
         time) against the significance threshold, and the folds it improved.</p>\n\
         <table><tr><th>hypothesis</th><th>gain</th><th>threshold</th><th>folds</th><th>outcome</th></tr>\n",
    );
    for s in &d.hypotheses {
        let _ = writeln!(
            h,
            "<tr><td><code>{}</code></td><td>{:.1}</td><td>{:.1}</td><td>{}/{}</td><td>{}</td></tr>",
            escape(&s.label),
            s.gain,
            s.threshold,
            s.folds_improved,
            s.fold_gains.len(),
            escape(&s.outcome())
        );
    }
    h.push_str("</table>\n</section>\n");
}

fn resimulation(h: &mut String, d: &Diagnosis, plots: &[Plot]) {
    let Some(rs) = &d.resim else { return };
    let _ = write!(
        h,
        "<section id=\"resimulation\"><h2>Re-simulation</h2><p class=\"meta\">{} open-loop windows of {:.1} s, each \
         started from the recorded state and driven by the recorded commands; median RMS state error.</p>\n\
         <table><tr><th>state</th><th>nominal</th><th>corrected</th></tr>\n",
        rs.windows.len(),
        rs.window_s
    );
    for (name, a, b) in rs.rows() {
        let _ = writeln!(h, "<tr><td>{name}</td><td>{a}</td><td>{b}</td></tr>");
    }
    h.push_str("</table>\n");
    for plot in plots.iter().filter(|x| x.kind == PlotKind::Resimulation) {
        figure(h, plot);
    }
    h.push_str("</section>\n");
}

fn figure(h: &mut String, plot: &Plot) {
    let _ = writeln!(
        h,
        "<figure>{}<figcaption><strong>{}.</strong> {}</figcaption></figure>",
        inline_svg(&plot.svg),
        escape(&plot.title),
        escape(&plot.caption)
    );
}

fn list_section(h: &mut String, id: &str, title: &str, items: &[String], empty: &str) {
    let _ = write!(h, "<section id=\"{id}\"><h2>{title}</h2>");
    if items.is_empty() {
        let _ = write!(h, "<p class=\"none\">{}</p>", escape(empty));
    } else {
        h.push_str("<ul>");
        for i in items {
            let _ = write!(h, "<li>{}</li>", escape(i));
        }
        h.push_str("</ul>");
    }
    h.push_str("</section>\n");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escapes_and_strips_the_xml_declaration() {
        assert_eq!(escape("a<b & \"c\""), "a&lt;b &amp; &quot;c&quot;");
        assert_eq!(inline_svg("<?xml version=\"1.0\"?>\n<svg/>"), "<svg/>");
        assert_eq!(inline_svg("<svg/>"), "<svg/>");
    }
}
