//! The core crate as a library: simulate a bundled scenario and print what each motor drew.
//! `cargo run -p omnisim-core --example simulate_scenario [NAME]` (the README shows it).
use omnisim_core::{scenarios, simulation};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let name = std::env::args()
        .nth(1)
        .unwrap_or("paperC-omni-square".into());
    let scenario = scenarios::find(&name).ok_or(format!("no bundled scenario {name}"))?;
    let result = simulation::simulate(&scenario.request())?;
    for m in &result.summary.motors {
        println!(
            "{}: mean |I| {:.3} A, peak {:.3} A",
            m.name, m.mean_abs_current_a, m.peak_current_a
        );
    }
    println!(
        "energy {:.2} J over {:.2} s",
        result.summary.total.energy_j, result.summary.duration_s
    );
    Ok(())
}
