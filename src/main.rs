//! The `thermogran` binary: parse arguments, call the library, map errors to exit codes.

use anyhow::{Context, Result};
use clap::Parser;
use std::io::Write;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use thermogran::cli::{BenchArgs, Cli, Command, MapArgs, PlotArgs, RunArgs};

/// Exit status of a run stopped with Ctrl-C.
const EXIT_INTERRUPTED: i32 = 130;

fn main() {
    let cli = Cli::parse();
    if let Err(e) = real_main(cli) {
        print_error(&e);
        std::process::exit(1);
    }
}

/// `error: …` on stderr in one write of the whole line: under mpirun, other processes'
/// lines (mpirun's own notices) would otherwise land between the pieces of a formatted
/// message.
fn print_error(e: &anyhow::Error) {
    let line = format!("error: {e:#}\n");
    let _ = std::io::stderr().write_all(line.as_bytes());
}

fn real_main(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Run(args) => run(args),
        Command::Check { case } => check(&case),
        Command::MeshInfo { file } => {
            say(thermogran::mesh::import::mesh_info(&file)?.to_string());
            Ok(())
        }
        Command::Map(args) => map(args),
        Command::Plot(args) => plot(args),
        Command::MakeMeshes { dir } => make_meshes(&dir),
        Command::Bench(args) => bench(args),
        Command::Study(args) => {
            for line in thermogran::study::run(&args)? {
                say(line);
            }
            Ok(())
        }
    }
}

/// `run`: build the scene, run it inside a thread pool of `--threads` workers, print the
/// summary; a run stopped by Ctrl-C exits with status 130.
#[cfg(not(feature = "mpi"))]
fn run(args: RunArgs) -> Result<()> {
    let scene = scene_of(&args, true)?;
    let stop = interrupt_flag()?;
    // the whole run inside the pool: parallel loops are then started from a worker
    // thread, not injected from outside and waited for (a context switch per loop,
    // which for small scenes cost more than the work)
    let sum = pool(&args)?.install(|| thermogran::driver::run(&scene, &options(&args), stop))?;
    print_summary(&sum);
    if sum.interrupted {
        // the shell's convention for a program stopped by SIGINT (128 + 2)
        std::process::exit(EXIT_INTERRUPTED);
    }
    Ok(())
}

/// `run` of the `--features mpi` binary on the ranks `mpirun -np N` started (one without
/// mpirun), each with a pool of `--threads` workers: MPI is started on the pool's thread
/// that drives the run, every rank runs the step, rank 0 alone writes the outputs and
/// prints the warnings, the progress, the summary or the error. Every rank ends with the
/// run's status (1 after an error, 130 after Ctrl-C), after rank 0 has printed.
#[cfg(feature = "mpi")]
fn run(args: RunArgs) -> Result<()> {
    use thermogran::parallel::comm::Comm;
    let stop = interrupt_flag()?;
    pool(&args)?.install(|| {
        let world = thermogran::parallel::mpi::start_run()?;
        let rank0 = world.ranks.rank == 0;
        let code = match run_on(&world, &args, stop) {
            Ok(sum) => {
                if rank0 {
                    print_summary(&sum);
                }
                sum.interrupted.then_some(EXIT_INTERRUPTED)
            }
            Err(e) => {
                if world.ranks.size > 1 && unshared(&e) {
                    // the other ranks do not know of it: this rank prints it and ends them
                    let r = world.ranks.rank;
                    let line = format!("error: {e:#} (found on rank {r}; all ranks stopped)\n");
                    let _ = std::io::stderr().write_all(line.as_bytes());
                    world.abort(1);
                }
                if rank0 {
                    print_error(&e);
                }
                Some(1)
            }
        };
        // no rank ends before rank 0 has printed: a non-zero status makes mpirun end the
        // other ranks
        world.all_gather(Vec::new());
        drop(world);
        if let Some(code) = code {
            std::process::exit(code);
        }
        Ok(())
    })
}

/// Whether `e` is an error that one rank alone found
/// ([`thermogran::parallel::step::AcrossError::unshared`]).
#[cfg(feature = "mpi")]
fn unshared(e: &anyhow::Error) -> bool {
    use thermogran::error::Error;
    e.chain()
        .any(|c| matches!(c.downcast_ref::<Error>(), Some(Error::Across(a)) if a.unshared()))
}

/// The run of `args` on this rank of `c` (the scene set up on every rank alike).
#[cfg(feature = "mpi")]
fn run_on(
    c: &dyn thermogran::parallel::comm::Comm,
    args: &RunArgs,
    stop: Arc<AtomicBool>,
) -> Result<thermogran::driver::RunSummary> {
    let scene = scene_of(args, c.ranks().rank == 0)?;
    Ok(thermogran::driver::run_on(c, &scene, &options(args), stop)?)
}

/// The scene of the run's case, its warnings printed if `warn`.
fn scene_of(args: &RunArgs, warn: bool) -> Result<thermogran::setup::Scene> {
    let scene = thermogran::setup::build_scene(thermogran::case::load_case(&args.case)?)?;
    if warn {
        for w in thermogran::driver::warnings(&scene, true) {
            eprintln!("warning: {w}");
        }
    }
    Ok(scene)
}

/// A flag that Ctrl-C raises: the run stops cleanly after the current step.
fn interrupt_flag() -> Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    let s2 = stop.clone();
    ctrlc::set_handler(move || s2.store(true, Ordering::Relaxed))
        .context("installing the Ctrl-C handler")?;
    Ok(stop)
}

/// The pool of `--threads` workers (all cores without it).
fn pool(args: &RunArgs) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0))
        .build()
        .context("starting the worker threads")
}

/// The driver's options of the run's arguments.
fn options(args: &RunArgs) -> thermogran::driver::RunOptions {
    thermogran::driver::RunOptions {
        output: args.output.clone(),
        overwrite: args.overwrite,
        quiet: args.quiet,
        restart: args.restart,
    }
}

/// The end-of-run summary on stderr: steps, time, particles, output directory, and the
/// wall-clock time per stage.
fn print_summary(sum: &thermogran::driver::RunSummary) {
    eprintln!(
        "{} {} steps to t = {:.6} s in {:.1} s; {} particles left, {} removed; output in {}",
        if sum.interrupted {
            "interrupted after"
        } else {
            "finished"
        },
        sum.steps,
        sum.time,
        sum.wall_seconds,
        sum.particles,
        sum.removed,
        sum.directory.display()
    );
    let t = &sum.stage_times;
    eprintln!(
        "time per stage: neighbour lists {:.1} s ({} builds), walls {:.1} s, pairs {:.1} s, integration {:.1} s, heat {:.1} s, output {:.1} s",
        t.neighbor.as_secs_f64(),
        sum.builds,
        t.walls.as_secs_f64(),
        t.pairs.as_secs_f64(),
        t.integrate.as_secs_f64(),
        t.heat.as_secs_f64(),
        sum.output_seconds
    );
    if sum.rank_particles.len() > 1 {
        let n: Vec<String> = sum.rank_particles.iter().map(|n| n.to_string()).collect();
        eprintln!("particles per rank at the end: {}", n.join(" "));
    }
}

/// `check`: validate a case, print the time-step analysis, the warnings and the mesh reports.
fn check(case: &Path) -> Result<()> {
    let scene = thermogran::setup::build_scene(thermogran::case::load_case(case)?)?;
    say(format!("{}: valid", case.display()));
    say(format!(
        "{} particles, {} meshes",
        scene.particles.len(),
        scene.meshes.len()
    ));
    say(format!("{}", scene.timestep));
    for w in thermogran::driver::warnings(&scene, false) {
        say(format!("warning: {w}"));
    }
    for r in &scene.mesh_reports {
        say(format!("{r}"));
    }
    Ok(())
}

/// `map`: render a mesh's per-triangle quantity of one frame to a PNG.
fn map(args: MapArgs) -> Result<()> {
    let MapArgs {
        result,
        mesh,
        quantity,
        frame,
        rise,
        view,
        output,
        width,
        height,
    } = args;
    let file = result_file(result);
    let frame = match frame.as_str() {
        "last" => None,
        n => Some(n.parse::<usize>().with_context(|| {
            format!("--frame: expected a frame number or \"last\", found \"{n}\"")
        })?),
    };
    let info = thermogran::output::read_wall_info(&file, &mesh)?;
    let (time, vertices, mut values) =
        thermogran::output::read_wall_frame(&file, &mesh, &quantity, frame)?;
    let mut label = quantity.clone();
    if rise {
        if quantity != "temperature" {
            anyhow::bail!("--rise: only with --quantity temperature (found {quantity})");
        }
        let (_, _, initial) =
            thermogran::output::read_wall_frame(&file, &mesh, &quantity, Some(0))?;
        values.iter_mut().zip(&initial).for_each(|(v, t0)| *v -= t0);
        label = "temperature rise".into();
    }
    if values.iter().any(|v| v.is_nan()) {
        anyhow::bail!(
            "{}: mesh `{mesh}` has no {quantity} field (NaN): its temperature is tracked only with `heat_transfer` in its [[mesh]]",
            file.display()
        );
    }
    let view = map_view(&view, &vertices)?;
    let req = thermogran::post::map::MapRequest {
        vertices: &vertices,
        triangles: &info.triangles,
        values: &values,
        quantity: &label,
        units: thermogran::output::wall_quantity_unit(&quantity),
        mesh_id: &mesh,
        time,
        view,
        width,
        height,
        range: None,
    };
    let m = thermogran::post::map::render_map(&req, &output)?;
    say(format!(
        "wrote {} ({}; {} {:.6e} .. {:.6e})",
        output.display(),
        m.view_used,
        label,
        m.min,
        m.max
    ));
    if m.edge_on_triangles > 0 {
        eprintln!(
            "note: {} triangles are seen edge-on in this view (not visible): try another --view (a box's walls: --view unfolded)",
            m.edge_on_triangles
        );
    }
    Ok(())
}

/// `plot`: status quantities against time, one panel each, to a PNG.
fn plot(args: PlotArgs) -> Result<()> {
    let PlotArgs {
        result,
        quantities,
        output,
        width,
        height,
    } = args;
    let file = result_file(result);
    let series = thermogran::output::read_status(&file)?;
    let title = format!("{}: status against time", file.display());
    let info = thermogran::post::plot::render_plot(
        &series,
        &quantities,
        &title,
        (width, height),
        &output,
    )?;
    for m in &info.missing {
        eprintln!("note: no panel for {m}: not in the run's [output] status");
    }
    say(format!(
        "wrote {} ({} panels: {})",
        output.display(),
        info.panels.len(),
        info.panels
            .iter()
            .map(|p| p.title.as_str())
            .collect::<Vec<_>>()
            .join("; ")
    ));
    Ok(())
}

/// `make-meshes`: write the project meshes into `dir`.
fn make_meshes(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    for p in thermogran::mesh::generate::write_project_meshes(dir)
        .with_context(|| format!("writing meshes into {}", dir.display()))?
    {
        say(format!("wrote {}", p.display()));
    }
    Ok(())
}

/// `bench`: the settling benchmark at each thread count (interleaved in stretches when
/// several are given), or its scene written out as a case.
fn bench(args: BenchArgs) -> Result<()> {
    let BenchArgs {
        particles,
        steps,
        threads,
        heat,
        stretch,
        fill,
        settle,
        write_case,
    } = args;
    let scene = thermogran::bench::BenchScene {
        fill: match fill.as_str() {
            "random" => thermogran::case::schema::Fill::Random,
            "lattice" => thermogran::case::schema::Fill::Lattice,
            other => {
                anyhow::bail!("bench --fill: expected \"random\" or \"lattice\", found \"{other}\"")
            }
        },
        settle_steps: settle,
        ..thermogran::bench::BenchScene::new(particles, &heat)
    };
    if let Some(dir) = write_case {
        let path = thermogran::bench::write_scene(&scene, &dir)?;
        say(format!("wrote {}", path.display()));
        return Ok(());
    }
    if threads.len() < 2 || stretch == 0 {
        for t in threads {
            let r = thermogran::bench::thread_pool(t)?
                .install(|| thermogran::bench::scene_benchmark_best_of(&scene, steps, 1))?;
            eprintln!("{}", r.stage_line());
            say(format!("{t} thread(s): {}", r));
        }
        return Ok(());
    }
    let rs = thermogran::bench::interleaved_benchmark(&scene, steps, &threads, stretch)?;
    for (t, r) in threads.iter().zip(&rs) {
        eprintln!("{}", r.stage_line());
        say(format!("{t} thread(s): {}", r));
    }
    for (t, r) in threads.iter().zip(&rs).skip(1) {
        say(format!(
            "{t} thread(s): {:.2}× the speed of {} thread(s) (taking turns in stretches of {stretch} steps)",
            r.particle_steps_per_second / rs[0].particle_steps_per_second,
            threads[0]
        ));
    }
    Ok(())
}

/// The `map --view` choice as a view of the mesh with these vertices.
fn map_view(view: &str, vertices: &[[f64; 3]]) -> Result<thermogran::post::map::View> {
    use thermogran::post::map::View;
    let ortho = |normal: [f64; 3]| View::Orthographic { normal };
    let centre = || {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for v in vertices {
            for k in 0..3 {
                lo[k] = lo[k].min(v[k]);
                hi[k] = hi[k].max(v[k]);
            }
        }
        [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k]))
    };
    Ok(match view {
        "auto" => View::Auto,
        "top" => ortho([0.0, 0.0, 1.0]),
        "front" => ortho([0.0, 1.0, 0.0]),
        "side" => ortho([1.0, 0.0, 0.0]),
        "unfolded" => View::Unfolded,
        "unrolled-x" | "unrolled-y" | "unrolled-z" => {
            let k = (view.as_bytes()[9] - b'x') as usize;
            let mut axis = [0.0; 3];
            axis[k] = 1.0;
            // through the box centre; the axial position is the world coordinate
            let mut origin = centre();
            origin[k] = 0.0;
            View::Unrolled { axis, origin }
        }
        other => anyhow::bail!(
            "--view: \"{other}\" is not a view; choose auto, top, front, side, unfolded, unrolled-x, unrolled-y or unrolled-z"
        ),
    })
}

/// A run's output directory stands for its result.h5.
fn result_file(result: std::path::PathBuf) -> std::path::PathBuf {
    if result.is_dir() {
        result.join(thermogran::output::RESULT_FILE)
    } else {
        result
    }
}

/// Print a line; a closed pipe (`thermogran check … | head`) ends the program quietly
/// instead of panicking.
fn say(line: impl std::fmt::Display) {
    let mut out = std::io::stdout().lock();
    if writeln!(out, "{line}").is_err() {
        std::process::exit(0);
    }
}
