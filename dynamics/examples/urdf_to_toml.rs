//! Converts the chain of a URDF into rmc's TOML model format (how `models/panda.toml` and
//! `models/ur5.toml` were made):
//!
//! `cargo run -p rmc-dynamics --example urdf_to_toml -- FILE.urdf [TIP] [JOINT=VALUE]...`
use rmc_dynamics::{UrdfOptions, toml_model, urdf};
use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(path) = args.first() else {
        eprintln!("usage: urdf_to_toml FILE.urdf [TIP] [JOINT=VALUE]...");
        return ExitCode::from(2);
    };
    let mut opts = UrdfOptions::default();
    for a in &args[1..] {
        match a.split_once('=') {
            Some((j, v)) => match v.parse() {
                Ok(v) => opts.lock.push((j.to_string(), v)),
                Err(_) => {
                    eprintln!("{a}: expected JOINT=VALUE with a number");
                    return ExitCode::from(2);
                }
            },
            None => opts.tip = Some(a.clone()),
        }
    }
    match urdf::load_file(path.as_ref(), &opts) {
        Ok(m) => {
            print!("{}", toml_model::to_toml(&m));
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("{e}");
            ExitCode::from(2)
        }
    }
}
