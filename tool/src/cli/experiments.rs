//! `rotormix experiments [--out DIR] [--quick] [--airframe NAME]`: reruns the paper's experiments
//! in the simulator, prints each table with the paper's real-flight values beside the simulated
//! ones, and writes SVG plots of the Fig. 6, 7, 8 and 9 analogues into DIR. `--airframe` flies them
//! on another preset ([`experiment_vehicle_on`]); on more than four rotors there is no Table II
//! (no one-shot mixer) and no Fig. 8.

use crate::sim::experiments::{
    experiment_vehicle_on, one_shot_yaw_torque_gain, run_all, FigureNine, Results, Scale, StepSummary, TableOne,
    TableOneRow, TableTwo, PAPER_TABLE_ONE, PAPER_TABLE_TWO, TRACK_A_MAX, TRACK_CRUISE, TRACK_V_MAX,
};
use crate::sim::trajectory::back_and_forth_ramp;
use crate::sim::LogRow;
use indicatif::{ProgressBar, ProgressStyle};
use plotters::prelude::*;
use rotormix::multirotor::Preset;
use std::error::Error;
use std::fmt::Write as _;
use std::path::Path;

/// The figures [`run`] writes into its output directory.
pub const PLOT_FILES: [&str; 7] = [
    "fig6_back_and_forth.svg",
    "fig7_tracking_errors.svg",
    "fig8_hover_yaw.svg",
    "fig9_prioritizing.svg",
    "fig9_clipping.svg",
    "fig9_asymmetric_prioritizing.svg",
    "fig9_asymmetric_clipping.svg",
];

/// The `--airframe` names, in the order of [`Preset::ALL`].
pub const AIRFRAMES: [&str; 7] = ["quad-x", "quad-plus", "hexa-x", "hexa-plus", "hexa-ppnnpn", "octo-x", "coaxial-x8"];

/// The preset named `name` (one of [`AIRFRAMES`]).
pub fn airframe(name: &str) -> Result<Preset, String> {
    AIRFRAMES
        .iter()
        .position(|&a| a == name)
        .map(|i| Preset::ALL[i])
        .ok_or_else(|| format!("unknown airframe `{name}`: one of {}", AIRFRAMES.join(", ")))
}

/// The plots [`run`] writes for `airframe`: [`PLOT_FILES`] without Fig. 8 on more than four rotors.
pub fn plot_files(airframe: Preset) -> Vec<&'static str> {
    PLOT_FILES.iter().copied().filter(|f| airframe.rotors() == 4 || !f.starts_with("fig8")).collect()
}

/// Runs every experiment (`quick`: CI-sized) on `airframe`, prints the tables and writes the plots
/// into `out`. Returns the printed report.
pub fn run(out: &Path, quick: bool, airframe: Preset) -> Result<String, Box<dyn Error>> {
    let vehicle = experiment_vehicle_on(airframe)?;
    let files: Vec<std::path::PathBuf> = plot_files(airframe).iter().map(|f| out.join(f)).collect();
    let file_refs: Vec<&Path> = files.iter().map(|f| f.as_path()).collect();
    crate::io::check_outputs(&[], &file_refs, &[out])?;
    let scale = if quick { Scale::quick() } else { Scale::full() };
    let bar = ProgressBar::new(scale.flights(vehicle.rotor_count()));
    bar.set_style(ProgressStyle::with_template("{bar:40} {pos}/{len} flights {msg}")?);
    let results = run_all(&scale, airframe, vehicle, &mut |label| {
        bar.set_message(label.to_string());
        bar.inc(1);
    })?;
    bar.finish_and_clear();
    let report = report(&results, &scale);
    print!("{report}");
    std::fs::create_dir_all(out)?;
    if let Err(e) = plots(&results, out) {
        eprintln!("warning: plots not written ({e})");
    } else {
        println!("plots written to {}", out.display());
    }
    Ok(report)
}

/// The tables as text (markdown), simulated values beside the paper's real-flight values.
pub fn report(r: &Results, scale: &Scale) -> String {
    let mut s = String::new();
    if r.airframe != Preset::QuadX {
        let name = AIRFRAMES[Preset::ALL.iter().position(|&p| p == r.airframe).unwrap_or(0)];
        let _ = writeln!(
            s,
            "Airframe: {name} ({} rotors, the reference vehicle's mass, inertia and arm; each rotor's thrust \
             and drag torque scaled by 4/N; the paper's values are for its quadrotor)\n",
            r.airframe.rotors()
        );
    }
    let _ = writeln!(
        s,
        "## Table I: body-rate controllers ({} back-and-forth motions, {} arm hits each)\n",
        scale.back_and_forth, scale.hits
    );
    table_one(&mut s, &r.table_one, true);
    for (name, t) in &r.sensitivity {
        let _ = writeln!(s, "\nSensitivity (not in the paper's setup), vehicle with {name}:\n");
        table_one(&mut s, t, false);
    }
    if let Some(t2) = &r.table_two {
        table_two(&mut s, t2, scale);
    } else {
        let _ = writeln!(s, "\n## Table II: not flown (the N-rotor mixer always iterates κ(f); no one-shot mixer)");
    }
    let _ = writeln!(
        s,
        "\n## Fig. 9: 1 m height + 90° yaw step, thrust limits 0.8/1.6 N per rotor × 4/N ({} runs each)\n",
        scale.step_runs
    );
    let _ = writeln!(s, "| scheme | mean max x deviation [m] | mean max y deviation [m] | mean yaw settle [s] | yaw unsettled | crashes |");
    let _ = writeln!(s, "|---|---|---|---|---|---|");
    for (vehicle, f9) in [("reference", &r.figure_nine), ("asymmetric (Table II vehicle)", &r.figure_nine_asymmetric)] {
        for (name, runs) in [("prioritizing", &f9.prioritizing), ("clipping", &f9.clipping)] {
            step_row(&mut s, &format!("{vehicle}: {name}"), &FigureNine::summary(runs));
        }
    }
    let _ = writeln!(
        s,
        "\nPaper (real flights, read off Fig. 9): prioritizing keeps x and y close to the reference and \
         settles yaw later; clipping deflects x/y a lot and crashed 1 of 10 runs."
    );
    s
}

fn table_two(s: &mut String, t2: &TableTwo, scale: &Scale) {
    let _ =
        writeln!(s, "\n## Table II: yaw error in a {:.0} s hover, one-shot vs iterative mixer\n", scale.hover_seconds);
    let _ = writeln!(s, "| yaw error [°] | sim one-shot | sim iterative | paper one-shot | paper iterative |");
    let _ = writeln!(s, "|---|---|---|---|---|");
    let rows = [("max", t2.one_shot.max, t2.iterative.max), ("mean", t2.one_shot.mean, t2.iterative.mean)];
    for (k, (name, a, b)) in rows.iter().chain([("std", t2.one_shot.std, t2.iterative.std)].iter()).enumerate() {
        let (pa, pb) = PAPER_TABLE_TWO[k];
        let _ = writeln!(s, "| {name} | {a:.3} | {b:.3} | {pa:.3} | {pb:.3} |");
    }
    let _ = writeln!(
        s,
        "\nSmall-signal yaw torque the one-shot mixer achieves per unit demanded at hover: {:.3} (iterative: 1)",
        one_shot_yaw_torque_gain()
    );
}

fn step_row(s: &mut String, name: &str, m: &StepSummary) {
    let _ = writeln!(
        s,
        "| {name} | {:.3} | {:.3} | {} | {} | {} |",
        m.max_dev_x,
        m.max_dev_y,
        if m.yaw_settle.is_nan() { "n/a".to_string() } else { format!("{:.2}", m.yaw_settle) },
        m.yaw_unsettled,
        m.crashes
    );
}

fn table_one(s: &mut String, t: &TableOne, with_paper: bool) {
    let head = if with_paper { " | paper (a) | paper (b) | paper (c)" } else { "" };
    let _ = writeln!(s, "| | sim (a) | sim (b) | sim (c){head} |");
    let _ = writeln!(s, "|---|---|---|---|{}", if with_paper { "---|---|---|" } else { "" });
    let names = ["μ(e_x) [cm]", "σ(e_x) [cm]", "μ(θ) [°]", "σ(θ) [°]", "μ(e_ωy) [°/s]", "σ(e_ωy) [°/s]"];
    let names = names.iter().chain(["μ(t_settle) [s]", "σ(t_settle) [s]"].iter());
    for (k, name) in names.enumerate() {
        let _ = write!(s, "| {name} |");
        for row in &t.rows {
            let stat = [row.e_x, row.theta, row.e_wy, row.settle][k / 2];
            let _ = write!(s, " {:.2} |", if k % 2 == 0 { stat.mean } else { stat.std });
        }
        if with_paper {
            for p in PAPER_TABLE_ONE {
                let _ = write!(s, " {:.2} |", p[k]);
            }
        }
        let _ = writeln!(s);
    }
    let unsettled: Vec<String> = t.rows.iter().map(|r| r.unsettled.to_string()).collect();
    let _ = writeln!(s, "| hits not settled | {} |{}", unsettled.join(" | "), if with_paper { " | | |" } else { "" });
}

/// One line of a plot.
struct Series {
    label: String,
    points: Vec<(f64, f64)>,
    color: RGBColor,
}

/// One panel of a stacked plot.
struct Panel {
    y_label: &'static str,
    series: Vec<Series>,
}

const CASE_COLORS: [RGBColor; 3] = [RGBColor(31, 119, 180), RGBColor(214, 39, 40), RGBColor(44, 160, 44)];

fn draw(path: &Path, title: &str, x_label: &str, panels: &[Panel]) -> Result<(), Box<dyn Error>> {
    let mut svg = String::new();
    draw_into(&mut svg, title, x_label, panels)?;
    crate::io::write_atomic(path, svg.as_bytes())?;
    Ok(())
}

fn draw_into(svg: &mut String, title: &str, x_label: &str, panels: &[Panel]) -> Result<(), Box<dyn Error>> {
    let root = SVGBackend::with_string(svg, (900, 260 * panels.len() as u32 + 40)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 20))?;
    for (area, panel) in root.split_evenly((panels.len(), 1)).iter().zip(panels) {
        let all = panel.series.iter().flat_map(|s| s.points.iter());
        let (x0, x1, y0, y1) = all.fold((f64::MAX, f64::MIN, f64::MAX, f64::MIN), |(a, b, c, d), &(x, y)| {
            (a.min(x), b.max(x), c.min(y), d.max(y))
        });
        let pad = ((y1 - y0) * 0.05).max(1e-6);
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .x_label_area_size(35)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))?;
        chart.configure_mesh().x_desc(x_label).y_desc(panel.y_label).draw()?;
        for s in &panel.series {
            let color = s.color;
            let drawn = chart.draw_series(LineSeries::new(s.points.iter().copied(), color.stroke_width(1)))?;
            if !s.label.is_empty() {
                drawn.label(s.label.as_str()).legend(move |(x, y)| PathElement::new([(x, y), (x + 15, y)], color));
            }
        }
        if panel.series.iter().any(|s| !s.label.is_empty()) {
            chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw()?;
        }
    }
    root.present()?;
    Ok(())
}

fn series(label: &str, color: RGBColor, rows: &[&LogRow], f: impl Fn(&LogRow) -> f64) -> Series {
    Series { label: label.to_string(), points: rows.iter().map(|r| (r.t, f(r))).collect(), color }
}

fn first_motion(row: &TableOneRow, one: f64) -> Vec<&LogRow> {
    let t0 = row.motion.0;
    row.tracking.iter().filter(|l| l.t >= t0 - 0.2 && l.t <= t0 + one + 0.3).collect()
}

fn plots(r: &Results, out: &Path) -> Result<(), Box<dyn Error>> {
    let t = &r.table_one;
    // The first back-and-forth motion of each controller.
    let one = 4.0 * back_and_forth_ramp(TRACK_V_MAX, TRACK_A_MAX) + 2.0 * TRACK_CRUISE;
    let deg = 180.0 / core::f64::consts::PI;
    let mut x = vec![series("reference", BLACK, &first_motion(&t.rows[0], one), |l| l.reference.position.x)];
    let mut wy = vec![series("(b) desired", BLACK, &first_motion(&t.rows[1], one), |l| l.command.rate.y * deg)];
    let (mut ex, mut th, mut ew) = (Vec::new(), Vec::new(), Vec::new());
    for (k, row) in t.rows.iter().enumerate() {
        let w = first_motion(row, one);
        let (lab, c) = (row.case.label(), CASE_COLORS[k]);
        x.push(series(lab, c, &w, |l| l.position.x));
        wy.push(series(lab, c, &w, |l| l.rate.y * deg));
        ex.push(series(lab, c, &w, |l| (l.reference.position.x - l.position.x) * 100.0));
        th.push(series(lab, c, &w, |l| l.thrust_direction_error() * deg));
        ew.push(series(lab, c, &w, |l| (l.command.rate.y - l.rate.y) * deg));
    }
    let fig6 = [Panel { y_label: "x [m]", series: x }, Panel { y_label: "ω_y [°/s]", series: wy }];
    draw(&out.join("fig6_back_and_forth.svg"), "Fig. 6 analogue: back-and-forth in x (sim)", "t [s]", &fig6)?;
    let fig7 = [
        Panel { y_label: "e_x [cm]", series: ex },
        Panel { y_label: "θ [°]", series: th },
        Panel { y_label: "e_ωy [°/s]", series: ew },
    ];
    draw(&out.join("fig7_tracking_errors.svg"), "Fig. 7 analogue: tracking errors (sim)", "t [s]", &fig7)?;
    if let Some(t2) = &r.table_two {
        let yaw = |label: &str, c, tr: &[(f64, f64)]| Series { label: label.into(), points: tr.to_vec(), color: c };
        let fig8 = [
            Panel { y_label: "yaw error [°]", series: vec![yaw("iterative", CASE_COLORS[2], &t2.iterative_trace)] },
            Panel { y_label: "yaw error [°]", series: vec![yaw("one-shot", CASE_COLORS[1], &t2.one_shot_trace)] },
        ];
        draw(&out.join("fig8_hover_yaw.svg"), "Fig. 8 analogue: hover yaw error (sim)", "t [s]", &fig8)?;
    }
    let f9 = [
        ("prioritizing", &r.figure_nine.prioritizing),
        ("clipping", &r.figure_nine.clipping),
        ("asymmetric_prioritizing", &r.figure_nine_asymmetric.prioritizing),
        ("asymmetric_clipping", &r.figure_nine_asymmetric.clipping),
    ];
    for (name, runs) in f9 {
        let axis = |k: usize, y_label: &'static str, scale: f64| Panel {
            y_label,
            series: runs
                .iter()
                .enumerate()
                .map(|(i, run)| Series {
                    label: String::new(),
                    points: run.trace.iter().map(|p| (p[0], p[k] * scale)).collect(),
                    color: {
                        let (r, g, b) = Palette99::pick(i).to_rgba().rgb();
                        RGBColor(r, g, b)
                    },
                })
                .collect(),
        };
        let panels = [axis(1, "x [m]", 1.0), axis(2, "y [m]", 1.0), axis(3, "z [m]", 1.0), axis(4, "yaw [°]", deg)];
        let title = format!("Fig. 9 analogue: height + yaw step, {name} (sim, {} runs)", runs.len());
        draw(&out.join(format!("fig9_{name}.svg")), &title, "t − t_step [s]", &panels)?;
    }
    Ok(())
}
