//! The `rescuemap` binary. Natively, the command: the viewer (`view`) and the headless tools
//! (simulate, pack, fuse, eval, report, info) over the same engine. Built for the browser
//! (wasm32, by Trunk), it starts the viewer on the page's canvas.

#[cfg(all(target_arch = "wasm32", feature = "app"))]
fn main() {
    rescuemap::app::start_web();
}

/// A wasm build without the viewer has nothing to start (it exists for the engine's tests).
#[cfg(all(target_arch = "wasm32", not(feature = "app")))]
fn main() {}

#[cfg(not(target_arch = "wasm32"))]
fn main() -> std::process::ExitCode {
    native::main()
}

#[cfg(not(target_arch = "wasm32"))]
mod native {
    use clap::{Parser, Subcommand};
    use rescuemap::cli::commands;
    use rescuemap::engine::Method;
    use std::path::PathBuf;

    #[derive(Parser, Debug)]
    #[command(
        name = "rescuemap",
        version,
        about = "Indoor/outdoor map of an emergency site from a response team's sensor logs"
    )]
    struct Cli {
        #[command(subcommand)]
        command: Command,
    }

    #[derive(Subcommand, Debug)]
    enum Command {
        /// Open the map viewer in a window, optionally on a drill (folder, zip, .rmap or log).
        View { drill: Option<PathBuf> },
        /// Simulate a scenario and write the drill folder.
        Simulate {
            scenario: PathBuf,
            #[arg(long)]
            out: PathBuf,
            #[arg(long, default_value_t = 1)]
            seed: u64,
            /// Override the scenario's duration (seconds).
            #[arg(long, allow_hyphen_values = true)]
            duration: Option<f64>,
            /// Override the LRS scan rate (scans per second).
            #[arg(long, allow_hyphen_values = true)]
            scan_hz: Option<f64>,
        },
        /// Write a drill as one compact .rmap bundle.
        Pack {
            drill: PathBuf,
            #[arg(long)]
            out: PathBuf,
        },
        /// Fuse a drill and export the map (ROS map_server PGM + YAML, and PNG).
        Fuse {
            drill: PathBuf,
            #[arg(long, default_value = "adaptive", value_parser = parse_method)]
            method: Method,
            /// Map at this time (seconds from the start); default the end.
            #[arg(long, allow_hyphen_values = true)]
            until: Option<f64>,
            /// File name prefix: DIR/site writes DIR/site.pgm, site.yaml and site.png.
            #[arg(long)]
            map_out: PathBuf,
            /// Also print the final weights and the weights of every window as JSON.
            #[arg(long)]
            json: bool,
            #[arg(long, default_value_t = 1)]
            seed: u64,
            /// Override an engine parameter, e.g. `--param surface.enabled=false` (repeatable).
            #[arg(long = "param", value_parser = parse_param)]
            params: Vec<(String, String)>,
        },
        /// Score every method against the drill's ground truth over time.
        Eval {
            drill: PathBuf,
            #[arg(long)]
            json: bool,
            /// Seconds between scores.
            #[arg(long, default_value_t = 50.0, allow_hyphen_values = true)]
            every: f64,
            #[arg(long, default_value = "adaptive,empirical,previous,logodds", value_delimiter = ',', value_parser = parse_method)]
            methods: Vec<Method>,
            #[arg(long, default_value_t = 1)]
            seed: u64,
            /// Override an engine parameter, e.g. `--param filter.beta_lrs=0.5` (repeatable).
            #[arg(long = "param", value_parser = parse_param)]
            params: Vec<(String, String)>,
        },
        /// Simulate scenarios over several seeds, evaluate every method, write results.md and charts.
        Report {
            #[arg(required = true)]
            scenarios: Vec<PathBuf>,
            #[arg(long, default_value = "1,2,3,4,5", value_delimiter = ',')]
            seeds: Vec<u64>,
            #[arg(long, default_value_t = 50.0, allow_hyphen_values = true)]
            every: f64,
            /// Override the scenarios' duration (seconds).
            #[arg(long, allow_hyphen_values = true)]
            duration: Option<f64>,
            #[arg(long, default_value = "docs")]
            out: PathBuf,
            #[arg(long, default_value_t = 2)]
            threads: usize,
        },
        /// Summarise a drill.
        Info { drill: PathBuf },
    }

    fn parse_method(s: &str) -> Result<Method, String> {
        Method::parse(s).ok_or_else(|| {
            let names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
            format!("unknown method {s:?}; one of {}", names.join(", "))
        })
    }

    fn parse_param(s: &str) -> Result<(String, String), String> {
        s.split_once('=')
            .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
            .ok_or_else(|| format!("expected KEY=VALUE, got {s:?}"))
    }

    pub fn main() -> std::process::ExitCode {
        let cli = Cli::parse();
        let result = match cli.command {
            Command::View { drill } => view(drill),
            Command::Simulate { scenario, out, seed, duration, scan_hz } => {
                commands::simulate(&scenario, &out, seed, duration, scan_hz)
            }
            Command::Pack { drill, out } => commands::pack(&drill, &out),
            Command::Fuse { drill, method, until, map_out, json, seed, params } => {
                commands::fuse(&drill, method, until, &map_out, json, seed, &params)
            }
            Command::Eval { drill, json, every, methods, seed, params } => {
                commands::eval(&drill, &methods, every, json, seed, &params)
            }
            Command::Info { drill } => commands::info(&drill),
            Command::Report { scenarios, seeds, every, duration, out, threads } => {
                rescuemap::cli::report::report(&rescuemap::cli::report::ReportSpec {
                    scenarios,
                    seeds,
                    every_s: every,
                    duration_s: duration,
                    out_dir: out,
                    threads,
                })
            }
        };
        match result {
            Ok(()) => std::process::ExitCode::SUCCESS,
            // `rescuemap eval … | head`: the reader has what it wanted; leave as a tool that
            // SIGPIPE ends would (128 + 13), without a message.
            Err(e) if rescuemap::cli::is_closed_pipe(&e) => std::process::ExitCode::from(141),
            Err(e) => {
                rescuemap::errln!("error: {e:#}");
                std::process::ExitCode::FAILURE
            }
        }
    }

    #[cfg(feature = "app")]
    fn view(drill: Option<PathBuf>) -> anyhow::Result<()> {
        let initial = match drill {
            Some(path) => Some((path.display().to_string(), commands::load(&path)?)),
            None => None,
        };
        rescuemap::app::run_native(initial).map_err(|e| anyhow::anyhow!(e))
    }

    #[cfg(not(feature = "app"))]
    fn view(_drill: Option<PathBuf>) -> anyhow::Result<()> {
        anyhow::bail!("this build of rescuemap has no viewer (built without the `app` feature)")
    }
}
