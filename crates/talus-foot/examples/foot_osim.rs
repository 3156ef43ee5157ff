//! Writes the talus-foot models used by the OpenSim comparison fixtures (tests/opensim_parity.rs):
//! `cargo run -p talus-foot --example foot_osim -- export 8 OUT.osim`
//! `cargo run -p talus-foot --example foot_osim -- graft 8 LEG.osim OUT.osim`

use talus_foot::{Dof, FootOptions};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().collect();
    let dof = Dof::from_count(
        a.get(2)
            .ok_or("usage: export|graft DOF [LEG] OUT")?
            .parse()?,
    )?;
    let opts = FootOptions::with_dof(dof);
    let (model, out) = match a.get(1).map(String::as_str) {
        Some("export") => (
            talus_foot::build_foot(&opts)?,
            a.get(3).ok_or("OUT missing")?,
        ),
        Some("graft") => {
            let leg = talus_osim::load_model(a.get(3).ok_or("LEG missing")?)?.model;
            (
                talus_foot::graft(&leg, &opts)?,
                a.get(4).ok_or("OUT missing")?,
            )
        }
        _ => return Err("first argument: export or graft".into()),
    };
    talus_osim::write_osim(&model, std::path::Path::new(out))?;
    eprintln!("wrote {out}");
    Ok(())
}
