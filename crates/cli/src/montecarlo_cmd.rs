//! `tremor-mpc montecarlo SPEC [--samples N] [--shard I/K] --out DIR`: a Monte Carlo study
//! over a scenario's keys, and `tremor-mpc montecarlo merge DIR... --out DIR`, which joins
//! shards into exactly the files of the whole study.
//!
//! Each folder holds `samples.csv` (a row per sample and controller), `summary.json` (the
//! distributions, the worst samples with their replay commands), `study.json` (which study and
//! which slice), `worst.md`, the figure `reduction` (PNG + SVG) and `timing.json`, the only
//! file with wall-clock times.

use crate::out_dir::OutDir;
use crate::plots;
use anyhow::{anyhow, bail, Context, Result};
use clap::{Args, Subcommand};
use serde_json::{json, Value};
use sim::montecarlo::{
    merge, rows_from_csv, rows_to_csv, run_samples, summary, Manifest, Outcome, Row, Shard,
    ShardData, Study, StudySpec, BUILTIN_STUDIES,
};
use sim::scenario::BUILTINS;
use sim::Scenario;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `montecarlo`.
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct MontecarloArgs {
    #[command(subcommand)]
    command: Option<MontecarloCommand>,
    /// A built-in study (see --list) or a study TOML file (format: docs/montecarlo.md).
    #[arg(required_unless_present = "list")]
    spec: Option<String>,
    /// Number of samples instead of the study's (part of the study: shards must agree).
    #[arg(long)]
    samples: Option<usize>,
    /// Compute only slice I of K (e.g. 3/8) of the samples; `montecarlo merge` joins slices.
    #[arg(long, value_name = "I/K")]
    shard: Option<String>,
    /// Output folder (default results/NAME, or results/NAME-shard-I-of-K).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace an existing output folder whole (only if it holds nothing but tremor-mpc's
    /// outputs); without it an existing folder is an error, found before anything runs.
    #[arg(long)]
    force: bool,
    /// List the built-in studies.
    #[arg(long)]
    list: bool,
}

/// `montecarlo` subcommands.
#[derive(Debug, Subcommand)]
enum MontecarloCommand {
    /// Join shard folders (`--shard I/K` of one study) into the files of the whole study.
    Merge(MergeArgs),
}

/// Arguments of `montecarlo merge`.
#[derive(Debug, Args)]
struct MergeArgs {
    /// The shards' output folders.
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Output folder of the merged study.
    #[arg(long)]
    out: PathBuf,
    /// Replace an existing output folder whole (as for the study itself).
    #[arg(long)]
    force: bool,
}

/// Runs `montecarlo` or `montecarlo merge`.
pub fn run(args: MontecarloArgs) -> Result<()> {
    if let Some(MontecarloCommand::Merge(m)) = args.command {
        return run_merge(m);
    }
    if args.list {
        for (name, text) in BUILTIN_STUDIES {
            let spec = StudySpec::from_toml(text, name)?;
            println!("{name}: {} samples of `{}`", spec.samples, spec.scenario);
        }
        return Ok(());
    }
    let arg = args
        .spec
        .ok_or_else(|| anyhow!("name a study (see --list)"))?;
    let study = load(&arg, args.samples)?;
    let shard = match &args.shard {
        Some(text) => Shard::parse(text)?,
        None => Shard::WHOLE,
    };
    let out = args.out.unwrap_or_else(|| {
        let name = &study.spec.name;
        PathBuf::from("results").join(if shard == Shard::WHOLE {
            name.clone()
        } else {
            format!("{name}-shard-{}-of-{}", shard.index, shard.count)
        })
    });
    let out = OutDir::check(&out, args.force, "--out")?;
    let range = shard.range(study.spec.samples);
    let controllers = study.controllers()?;
    println!(
        "study `{}`: samples {}..{} of {} ({} controllers each: {}), {} threads",
        study.spec.name,
        range.start,
        range.end,
        study.spec.samples,
        controllers.len(),
        controllers.join(", "),
        rayon::current_num_threads()
    );
    let bar = indicatif::ProgressBar::new(range.len() as u64);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{bar:40} {pos}/{len} samples, {elapsed} (eta {eta})",
    ) {
        bar.set_style(style);
    }
    let start = Instant::now();
    let rows = run_samples(&study, range.clone(), &|| bar.inc(1))?;
    let wall = start.elapsed().as_secs_f64();
    bar.finish_and_clear();
    let manifest = Manifest::new(&study, shard)?;
    let dir = out.create()?;
    write_outputs(dir, &study, &manifest, &study.drawn_keys(), &rows)?;
    let timing = json!({
        "wall_s": wall,
        "samples": range.len(),
        "controllers": controllers.len(),
        "threads": rayon::current_num_threads(),
        "wall_s_per_sample": if range.is_empty() { Value::Null } else { json!(wall / range.len() as f64) },
    });
    write(
        dir,
        "timing.json",
        &(serde_json::to_string_pretty(&timing)? + "\n"),
    )?;
    println!(
        "{:.1} s for {} samples; wrote {}",
        wall,
        range.len(),
        dir.display()
    );
    Ok(())
}

/// A built-in study or a study file, with `samples` in place of its own count.
fn load(arg: &str, samples: Option<usize>) -> Result<Study> {
    let mut spec = match BUILTIN_STUDIES.iter().find(|(n, _)| *n == arg) {
        Some((name, text)) => StudySpec::from_toml(text, &format!("built-in study `{name}`"))?,
        None => {
            let text = std::fs::read_to_string(arg).with_context(|| {
                let names: Vec<&str> = BUILTIN_STUDIES.iter().map(|(n, _)| *n).collect();
                format!(
                    "`{arg}` is neither a built-in study ({}) nor a readable file",
                    names.join(", ")
                )
            })?;
            StudySpec::from_toml(&text, arg)?
        }
    };
    if let Some(n) = samples {
        spec.samples = n;
    }
    let (text, source, recording) = match BUILTINS.iter().find(|(n, _)| *n == spec.scenario) {
        Some((name, text)) => (text.to_string(), format!("built-in `{name}`"), None),
        None => {
            let text = std::fs::read_to_string(&spec.scenario).with_context(|| {
                format!(
                    "the study's `scenario` = `{}` is neither a built-in scenario nor a readable file",
                    spec.scenario
                )
            })?;
            let recording = Scenario::load(&spec.scenario)?.recording;
            (text, spec.scenario.clone(), recording)
        }
    };
    Ok(Study::new(spec, &text, &source, recording)?)
}

fn write(dir: &Path, name: &str, text: &str) -> Result<()> {
    let path = dir.join(name);
    std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))
}

/// Writes every file of a study folder but `timing.json` (all of them functions of the
/// manifest and the rows only) and prints the summary table.
fn write_outputs(
    dir: &Path,
    study: &Study,
    manifest: &Manifest,
    keys: &[String],
    rows: &[Row],
) -> Result<()> {
    write(dir, "study.json", &manifest.to_json()?)?;
    write(dir, "samples.csv", &rows_to_csv(keys, rows)?)?;
    let summary = summary(study, rows)?;
    write(
        dir,
        "summary.json",
        &(serde_json::to_string_pretty(&summary)? + "\n"),
    )?;
    let controllers = study.controllers()?;
    let reductions = |key: &str, axis: usize| -> Vec<f64> {
        rows.iter()
            .filter(|r| r.controller == key)
            .filter_map(|r| match &r.outcome {
                Outcome::Done(m) => m.band_reduction.map(|b| 100.0 * b[axis]),
                Outcome::Failed(_) => None,
            })
            .collect()
    };
    let panels = ["RUD", "FE"]
        .iter()
        .enumerate()
        .map(|(a, axis)| {
            let sets = controllers
                .iter()
                .filter(|k| *k != "passive")
                .map(|k| (k.clone(), reductions(k, a)))
                .collect();
            (format!("{axis}: fraction of samples"), sets)
        })
        .collect();
    plots::write_cdfs(
        dir,
        "reduction",
        &format!(
            "{}: tremor-band error power removed vs passive",
            study.spec.name
        ),
        "reduction (%)",
        panels,
    )?;
    write(dir, "worst.md", &worst_md(&summary))?;
    print!("{}", table(&summary));
    Ok(())
}

fn triple(v: &Value, key: &str) -> String {
    match &v[key] {
        Value::Array(a) if a.len() == 2 => {
            let pct = |x: &Value| {
                x.as_f64()
                    .map_or("-".into(), |f| format!("{:.1}", 100.0 * f))
            };
            format!("{}/{}", pct(&a[0]), pct(&a[1]))
        }
        _ => "-".into(),
    }
}

/// The printed table: per controller the reduction's median, 5th percentile and minimum (%)
/// over the `n` samples where it and passive ran to the end, and the runs ended early, failed
/// and with torques outside the limits.
fn table(summary: &Value) -> String {
    let mut s = format!(
        "{:<12} {:>5} {:>14} {:>14} {:>14} {:>6} {:>6} {:>6}\n",
        "controller", "n", "median RUD/FE", "p5 RUD/FE", "min RUD/FE", "early", "failed", "|u|>"
    );
    let count = |v: &Value| v.as_u64().unwrap_or(0);
    if let Some(map) = summary["controllers"].as_object() {
        for (key, c) in map {
            let r = &c["tremor_band_power_reduction"];
            let _ = writeln!(
                s,
                "{key:<12} {:>5} {:>14} {:>14} {:>14} {:>6} {:>6} {:>6}",
                count(&r["samples"]),
                triple(r, "median"),
                triple(r, "p5"),
                triple(r, "min"),
                count(&c["ended_early"]),
                count(&c["failed"]),
                count(&c["torque_limit_violations"])
            );
        }
    }
    s
}

/// `worst.md`: each controller's worst samples with the commands that replay them.
fn worst_md(summary: &Value) -> String {
    let mut s = format!(
        "# Worst samples of `{}`\n\nPer controller, the samples with failed runs, runs the \
         plant ended early, then the lowest tremor-band reduction on the worse axis.\n",
        summary["study"].as_str().unwrap_or("")
    );
    if let Some(map) = summary["controllers"].as_object() {
        for (key, c) in map {
            let Some(worst) = c["worst"].as_array() else {
                continue;
            };
            let _ = writeln!(s, "\n## {key}\n");
            for w in worst {
                let _ = writeln!(
                    s,
                    "- sample {} ({}), reduction RUD/FE {} %:\n\n  ```sh\n  {}\n  ```",
                    w["sample"],
                    w["status"].as_str().unwrap_or(""),
                    triple(w, "tremor_band_power_reduction"),
                    w["replay"].as_str().unwrap_or("")
                );
            }
        }
    }
    s
}

/// Reads one shard folder.
fn read_shard(dir: &Path) -> Result<ShardData> {
    let read = |name: &str| {
        let path = dir.join(name);
        std::fs::read_to_string(&path).with_context(|| {
            format!(
                "{}: reading {name} (is it a `montecarlo` output folder?)",
                dir.display()
            )
        })
    };
    let source = dir.display().to_string();
    let manifest = Manifest::from_json(&read("study.json")?, &format!("{source}/study.json"))?;
    let (drawn_keys, rows) =
        rows_from_csv(&read("samples.csv")?, &format!("{source}/samples.csv"))?;
    Ok(ShardData {
        source,
        manifest,
        drawn_keys,
        rows,
    })
}

fn run_merge(args: MergeArgs) -> Result<()> {
    let out = OutDir::check(&args.out, args.force, "--out")?;
    for d in &args.dirs {
        if d == out.path() {
            bail!(
                "--out {} is also a shard to merge; name another folder",
                d.display()
            );
        }
    }
    let shards = args
        .dirs
        .iter()
        .map(|d| read_shard(d))
        .collect::<Result<Vec<_>>>()?;
    let timings: Vec<Value> = args
        .dirs
        .iter()
        .map(|d| {
            let t = std::fs::read_to_string(d.join("timing.json")).ok();
            let t = t.and_then(|t| serde_json::from_str::<Value>(&t).ok());
            json!({"shard": d.display().to_string(), "timing": t})
        })
        .collect();
    let (manifest, keys, rows) = merge(shards)?;
    let study = manifest.study()?;
    let dir = out.create()?;
    write_outputs(dir, &study, &manifest, &keys, &rows)?;
    write(
        dir,
        "timing.json",
        &(serde_json::to_string_pretty(&json!({"merged_from": timings}))? + "\n"),
    )?;
    println!(
        "merged {} shards ({} samples) into {}",
        args.dirs.len(),
        manifest.samples,
        dir.display()
    );
    Ok(())
}
