//! talus as a library, from files to joint powers: load a model, read a trial (markers and an
//! ExternalLoads file), run the Kalman-smoother IK, inverse dynamics with and without the
//! ligaments, the ligament forces and the joint powers.
//!
//! Run it on the outputs of `talus demo` (the 8-DOF foot, a synthetic stance):
//! `cargo run --release -- demo --out talus-demo` then
//! `cargo run --release -p talus --example ik_id_power -- talus-demo`.

use talus::tools::ik::{IkInput, IkMethod, IkSettings};
use talus::tools::{IdInput, IdSettings, id, ik, ligament_forces as lig, power};
use talus::{io, osim, trial::Table};

fn main() -> anyhow::Result<()> {
    let dir = std::path::PathBuf::from(std::env::args().nth(1).unwrap_or("talus-demo".into()));
    let model = osim::load_model(dir.join("foot_8dof_r.osim"))?.model;
    let markers = io::read_trc(dir.join("markers.trc"))?.to_markers("markers.trc")?;
    let xml = osim::setup::ExternalLoads::read(dir.join("grf.xml"))?;
    let grf = io::read_sto(dir.join("grf.mot"))?;
    let loads = xml.to_loads(&grf, "grf.xml", "grf.mot")?;
    let smoother = IkSettings {
        method: IkMethod::Kalman,
        ..Default::default()
    };
    let ik = ik::run(
        &model,
        &IkInput {
            markers: &markers,
            coordinates: None,
        },
        &smoother,
    )?;
    let q = ik.motion_table();
    let input = IdInput {
        coordinates: &q,
        loads: &loads,
    };
    let exclude = vec!["Muscles".into(), "Ligaments".into()];
    let net = id::run(
        &model,
        &input,
        &IdSettings {
            forces_to_exclude: exclude,
            ..Default::default()
        },
    )?;
    let muscles = id::run(&model, &input, &IdSettings::default())?; // what the ligaments leave
    let trajectory = &net.trajectory;
    let ligaments = lig::run(
        &model,
        &lig::LigamentForcesInput { trajectory },
        &Default::default(),
    )?;
    let moments = &net.generalized_forces;
    let powers = power::run(
        &model,
        &power::PowerInput {
            moments,
            trajectory,
        },
        &Default::default(),
    )?;
    let peak = |t: &Table, c: &str| {
        t.column(c)
            .unwrap_or_default()
            .iter()
            .fold(0.0, |m: f64, x| m.max(x.abs()))
    };
    let ankle = |t: &Table| peak(t, "ankle_pfdf_r_moment");
    println!(
        "ankle moment peak {:.1} N m, {:.1} N m without the ligaments' share",
        ankle(moments),
        ankle(&muscles.generalized_forces)
    );
    println!(
        "ankle power peak {:.1} W; plantar fascia (1st ray) peak {:.1} N",
        peak(&powers.power, "ankle_pfdf_r_power"),
        peak(&ligaments.tension, "PlantarFascia1Ph_r")
    );
    Ok(())
}
