//! The stand figures: thrust f(u) (the paper's Fig. 3) and κ(f) (Fig. 4) as SVG.

use super::StandFit;
use rotormix::rotor::Quadratic;
use std::fmt;
use std::path::{Path, PathBuf};

/// Draws `<stem>-thrust.svg` (measured thrust vs u with the full and the pure-quadratic fit, like
/// the paper's Fig. 3) and, with torque, `<stem>-kappa.svg` (measured τ/f vs f with κ(f) of eq. 5
/// and the constant κ, like Fig. 4) into `dir`. Returns the files written.
pub fn plot(fit: &StandFit, title: &str, dir: &Path, stem: &str) -> Result<Vec<PathBuf>, String> {
    use plotters::prelude::*;
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: cannot create the directory: {e}", dir.display()))?;
    let mut written = Vec::new();
    let e = |x: &dyn fmt::Display| x.to_string();
    let save =
        |path: &std::path::Path, svg: &str| crate::io::write_atomic(path, svg.as_bytes()).map_err(|x| x.to_string());

    let [thrust_path, kappa_path] = plot_files(dir, stem);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (720, 480)).into_drawing_area();
        root.fill(&WHITE).map_err(|x| e(&x))?;
        let (u0, u1) = (fit.u_span.0.min(0.0), fit.u_span.1.max(fit.u_span.0 + 1e-6));
        let fmax = fit.used.iter().map(|r| r.thrust).fold(0.0, f64::max) * 1.1;
        let mut chart = ChartBuilder::on(&root)
            .caption(format!("{title}: thrust f(u)"), ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(u0..u1, 0.0..fmax)
            .map_err(|x| e(&x))?;
        chart
            .configure_mesh()
            .x_desc("u (normalised command)")
            .y_desc("thrust per rotor [N]")
            .draw()
            .map_err(|x| e(&x))?;
        chart
            .draw_series(fit.used.iter().map(|r| Circle::new((r.u, r.thrust), 2, BLUE.mix(0.4).filled())))
            .map_err(|x| e(&x))?
            .label("measured")
            .legend(|(x, y)| Circle::new((x, y), 3, BLUE.filled()));
        let curve =
            |p: Quadratic<f64>| (0..=200).map(move |k| u0 + (u1 - u0) * k as f64 / 200.0).map(move |u| (u, p.eval(u)));
        let t = fit.thrust;
        chart
            .draw_series(LineSeries::new(curve(t.poly), RED.stroke_width(2)))
            .map_err(|x| e(&x))?
            .label(format!("k2 u² + k1 u + k0 (RMS {:.3} N)", t.rms))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
        let p = fit.thrust_pure;
        chart
            .draw_series(LineSeries::new(curve(p.poly), BLACK.stroke_width(1)))
            .map_err(|x| e(&x))?
            .label(format!("k u² (RMS {:.3} N)", p.rms))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
        chart
            .configure_series_labels()
            .border_style(BLACK)
            .background_style(WHITE.mix(0.8))
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(|x| e(&x))?;
        root.present().map_err(|x| e(&x))?;
    }
    save(&thrust_path, &svg)?;
    written.push(thrust_path);

    if let (Some(_), Some((kc, _))) = (fit.torque, fit.kappa_constant) {
        let mut svg = String::new();
        let root = SVGBackend::with_string(&mut svg, (720, 480)).into_drawing_area();
        root.fill(&WHITE).map_err(|x| e(&x))?;
        let fmax = fit.used.iter().map(|r| r.thrust).fold(0.0, f64::max);
        let pts: Vec<(f64, f64)> = fit
            .used
            .iter()
            .filter(|r| r.thrust > 0.05 * fmax)
            .map(|r| (r.thrust, r.torque.unwrap_or(0.0) / r.thrust))
            .collect();
        let mut ks: Vec<f64> = pts.iter().map(|p| p.1).collect();
        ks.sort_by(f64::total_cmp);
        let (klo, khi) = (ks[ks.len() / 50], ks[ks.len() - 1 - ks.len() / 50]);
        let pad = 0.15 * (khi - klo).max(0.1 * kc.abs());
        let (kmin, kmax) = ((klo - pad).min(kc - pad), (khi + pad).max(kc + pad));
        let fmin = fit.thrust.poly.eval(fit.u_span.0).max(0.05 * fmax);
        let mut chart = ChartBuilder::on(&root)
            .caption(format!("{title}: κ(f) = τ(u(f))/f"), ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..fmax * 1.05, kmin..kmax)
            .map_err(|x| e(&x))?;
        chart.configure_mesh().x_desc("thrust per rotor f [N]").y_desc("κ [m]").draw().map_err(|x| e(&x))?;
        chart
            .draw_series(
                pts.iter().filter(|p| p.1 > kmin && p.1 < kmax).map(|&p| Circle::new(p, 2, BLUE.mix(0.4).filled())),
            )
            .map_err(|x| e(&x))?
            .label("measured τ/f")
            .legend(|(x, y)| Circle::new((x, y), 3, BLUE.filled()));
        let curve: Vec<(f64, f64)> = (0..=200)
            .map(|k| fmin + (fmax - fmin) * k as f64 / 200.0)
            .filter_map(|f| fit.kappa(f).map(|k| (f, k)))
            .filter(|p| p.1 > kmin && p.1 < kmax)
            .collect();
        chart
            .draw_series(LineSeries::new(curve, RED.stroke_width(2)))
            .map_err(|x| e(&x))?
            .label("κ(f) from the fitted f(u), τ(u) (eq. 5)")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
        chart
            .draw_series(LineSeries::new(vec![(0.0, kc), (fmax * 1.05, kc)], BLACK))
            .map_err(|x| e(&x))?
            .label(format!("constant κ = {kc:.4} m"))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
        chart
            .configure_series_labels()
            .border_style(BLACK)
            .background_style(WHITE.mix(0.8))
            .draw()
            .map_err(|x| e(&x))?;
        root.present().map_err(|x| e(&x))?;
        drop(chart);
        drop(root);
        save(&kappa_path, &svg)?;
        written.push(kappa_path);
    }
    Ok(written)
}

/// The figures [`plot()`] may write into `dir`: `<stem>-thrust.svg` and `<stem>-kappa.svg`.
pub fn plot_files(dir: &Path, stem: &str) -> [PathBuf; 2] {
    [dir.join(format!("{stem}-thrust.svg")), dir.join(format!("{stem}-kappa.svg"))]
}
