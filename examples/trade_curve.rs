//! Sleeping's trade curve in the corner dam break: speed-up against height-map error, one point
//! per threshold setting (the measurement of `docs/sleeping.md`, "Trade curves").
//!
//! ```sh
//! cargo run --release --example trade_curve -- DIR SIZE PAPER_SPEEDUP OUT.png > table.md
//! ```
//!
//! `DIR` holds the results of `corner_thresholds` (the same JSON as `sleepy-sph bench --scene
//! corner-dam-break --out`): `off_SIZE.json` (the standard run, the reference),
//! `off_jitter_SIZE.json` (the same run from positions jittered by 1e-4 spacing: the chaos
//! floor) and every other `*_SIZE*.json`, a sleeping run each (`paper_SIZE_E=0.01.json`, ...).
//! Speed-ups are ratios of the runs' own CPU times (`cpu_s`, user + system, the scene build
//! excluded) against the standard run's; errors are RMS differences of the free-surface height
//! maps at 4 s and 6 s against the standard run's, in spacings. Prints a Markdown table and
//! draws two panels (4 s, 6 s) in `OUT.png`, with the chaos floor and the bound
//! max(1 spacing, 2 × floor) as vertical lines and the paper's speed-up (`PAPER_SPEEDUP`, 1.41
//! at 50k, 1.87 at 100k) as a horizontal one.

#[allow(dead_code)]
#[path = "../src/cli/corner.rs"]
mod corner;

use corner::{CornerResult, compare_height_maps};
use plotters::prelude::*;
use std::path::Path;

/// One sleeping run: its name, mode, mean active share, speed-up, errors at 4 s and 6 s.
struct Point {
    name: String,
    mode: String,
    active: f64,
    speedup: f64,
    err: [f64; 2],
    cpu: f64,
}

fn load(p: &Path) -> Result<CornerResult, String> {
    let text = std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", p.display()))
}

fn error_at(a: &CornerResult, b: &CornerResult, t: f64) -> Result<f64, String> {
    compare_height_maps(a, b)
        .into_iter()
        .find(|(s, _)| (s - t).abs() < 1e-6)
        .map(|(_, e)| e)
        .ok_or_else(|| format!("no height map at {t} s in both runs"))
}

/// The speed-up at which the curve through `pts` (sorted by speed-up) reaches `s`, and the error
/// there, linearly interpolated between the two settings around it (None if no pair brackets it).
fn error_at_speedup(pts: &[&Point], s: f64, k: usize) -> Option<f64> {
    let mut v: Vec<(f64, f64)> = pts.iter().map(|p| (p.speedup, p.err[k])).collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    v.windows(2).find_map(|w| {
        let ((s0, e0), (s1, e1)) = (w[0], w[1]);
        (s0 <= s && s <= s1 && s1 > s0).then(|| e0 + (e1 - e0) * (s - s0) / (s1 - s0))
    })
}

fn register_font() -> Result<(), String> {
    plotters::style::register_font(
        "sans-serif",
        FontStyle::Normal,
        epaint_default_fonts::HACK_REGULAR,
    )
    .map_err(|_| "the bundled font could not be loaded".to_string())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().collect();
    if a.len() != 5 {
        return Err("usage: trade_curve DIR SIZE PAPER_SPEEDUP OUT.png".into());
    }
    let dir = Path::new(&a[1]);
    let size = &a[2];
    let paper: f64 = a[3]
        .parse()
        .map_err(|e| format!("PAPER_SPEEDUP {:?}: {e}", a[3]))?;
    let off = load(&dir.join(format!("off_{size}.json")))?;
    let jitter = load(&dir.join(format!("off_jitter_{size}.json")))?;
    let floor = [error_at(&off, &jitter, 4.0)?, error_at(&off, &jitter, 6.0)?];
    let bound = floor.map(|f| f.max(0.0) * 2.0).map(|b| b.max(1.0));
    let mut names: Vec<String> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| {
            n.ends_with(".json")
                && (n.contains(&format!("_{size}_")) || n.ends_with(&format!("_{size}.json")))
                && !n.starts_with("off_")
        })
        .collect();
    names.sort();
    let mut pts = Vec::new();
    for n in &names {
        let r = load(&dir.join(n))?;
        let active = r.awake_fraction.iter().map(|x| x.2).sum::<f64>()
            / r.awake_fraction.len().max(1) as f64;
        pts.push(Point {
            name: n.trim_end_matches(".json").to_string(),
            mode: r.sleep.clone(),
            active,
            speedup: off.cpu_s / r.cpu_s,
            err: [error_at(&off, &r, 4.0)?, error_at(&off, &r, 6.0)?],
            cpu: r.cpu_s,
        });
    }
    println!(
        "{} particles; standard run {:.0} CPU s, jittered {:.0} CPU s; chaos floor {:.2} / {:.2} spacings at 4 / 6 s, bound {:.2} / {:.2}",
        off.particles, off.cpu_s, jitter.cpu_s, floor[0], floor[1], bound[0], bound[1]
    );
    println!();
    println!(
        "| run | mode | CPU s | speed-up | mean active % | height RMS at 4 s | at 6 s | within the bound at 6 s? |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- | --- |");
    for p in &pts {
        println!(
            "| {} | {} | {:.0} | {:.2} | {:.1} | {:.2} | {:.2} | {} |",
            p.name,
            p.mode,
            p.cpu,
            p.speedup,
            100.0 * p.active,
            p.err[0],
            p.err[1],
            if p.err[1] <= bound[1] { "yes" } else { "no" }
        );
    }
    println!();
    for mode in ["adaptive", "paper"] {
        let m: Vec<&Point> = pts.iter().filter(|p| p.mode == mode).collect();
        for (k, t) in [(0, 4), (1, 6)] {
            match error_at_speedup(&m, paper, k) {
                Some(e) => println!(
                    "{mode}: at the paper's {paper:.2}x the curve's error at {t} s is {e:.2} spacings (interpolated)"
                ),
                None => println!(
                    "{mode}: no two settings bracket the paper's {paper:.2}x (error at {t} s not interpolated)"
                ),
            }
        }
    }

    register_font()?;
    let (w, h) = (1200u32, 520u32);
    let mut buf = vec![0u8; 3 * w as usize * h as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        let panels = root.split_evenly((1, 2));
        let max_e = pts
            .iter()
            .flat_map(|p| p.err)
            .chain(bound)
            .fold(0.0f64, f64::max)
            * 1.1;
        let max_s = pts
            .iter()
            .map(|p| p.speedup)
            .chain([paper])
            .fold(1.0f64, f64::max)
            * 1.1;
        for (k, panel) in panels.iter().enumerate() {
            let t = [4, 6][k];
            let mut chart = ChartBuilder::on(panel)
                .caption(
                    format!("{} particles, height map at {t} s", off.particles),
                    ("sans-serif", 20),
                )
                .margin(12)
                .x_label_area_size(44)
                .y_label_area_size(56)
                .build_cartesian_2d(0.0..max_e, 0.0..max_s)?;
            chart
                .configure_mesh()
                .x_desc("height-map RMS against the standard run (spacings)")
                .y_desc("speed-up (CPU time)")
                .label_style(("sans-serif", 13))
                .axis_desc_style(("sans-serif", 14))
                .bold_line_style(RGBColor(205, 205, 205))
                .light_line_style(RGBColor(238, 238, 238))
                .draw()?;
            let grey = RGBColor(120, 120, 120);
            chart
                .draw_series(LineSeries::new(
                    [(floor[k], 0.0), (floor[k], max_s)],
                    grey.stroke_width(2),
                ))?
                .label("chaos floor")
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], grey));
            let orange = RGBColor(230, 120, 0);
            chart
                .draw_series(LineSeries::new(
                    [(bound[k], 0.0), (bound[k], max_s)],
                    orange.stroke_width(2),
                ))?
                .label("bound max(1, 2 x floor)")
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], orange));
            chart
                .draw_series(LineSeries::new(
                    [(0.0, paper), (max_e, paper)],
                    BLACK.stroke_width(1),
                ))?
                .label(format!("paper's speed-up {paper:.2}x"))
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
            for (mode, color) in [
                ("adaptive", RGBColor(20, 80, 230)),
                ("paper", RGBColor(220, 30, 30)),
            ] {
                let mut m: Vec<(f64, f64)> = pts
                    .iter()
                    .filter(|p| p.mode == mode)
                    .map(|p| (p.err[k], p.speedup))
                    .collect();
                m.sort_by(|a, b| a.1.total_cmp(&b.1));
                chart.draw_series(LineSeries::new(m.clone(), color.mix(0.4)))?;
                chart
                    .draw_series(
                        m.iter()
                            .map(|&(x, y)| Circle::new((x, y), 5, color.filled())),
                    )?
                    .label(mode)
                    .legend(move |(x, y)| Circle::new((x + 10, y), 5, color.filled()));
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .label_font(("sans-serif", 13))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .draw()?;
        }
        root.present()?;
    }
    let file = std::fs::File::create(&a[4]).map_err(|e| format!("{}: {e}", a[4]))?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.write_header()?.write_image_data(&buf)?;
    Ok(())
}
