//! `talus events`: foot strike and foot off from the force plates of a GRF file (each plate's
//! foot from the ExternalLoads that applies it) and, where no plate saw the foot, from the
//! markers by Zeni's method (`talus_tools::events`), written as a small table.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow};
use talus_tools::events::{self, Event, Side};

use crate::plan::{FilePlan, Outputs};
use crate::report::{Global, Summary};

/// Marker events within this of a plate event of the same foot and kind are the plate's (s).
pub const SAME_EVENT_S: f64 = 0.1;

/// What `talus events` was asked.
#[derive(Debug, Clone)]
pub struct EventsJob {
    /// GRF table (.mot/.sto) with each plate's force columns.
    pub grf: PathBuf,
    /// ExternalLoads naming each plate's force columns and the body it is applied to.
    pub external_loads: PathBuf,
    /// Vertical force threshold (N).
    pub threshold: f64,
    /// Marker trial (.trc) for the events no plate saw.
    pub markers: Option<PathBuf>,
    /// Sacrum, right and left heel, right and left toe marker names.
    pub names: [String; 5],
    /// The events table (.tsv).
    pub out: PathBuf,
}

/// The foot of a body name: `calcn_r`, `toes_l`, `foot_r`... by its `_r` / `_l` ending.
fn side_of(body: &str) -> Option<Side> {
    if body.ends_with("_r") {
        Some(Side::Right)
    } else if body.ends_with("_l") {
        Some(Side::Left)
    } else {
        None
    }
}

/// The plates' events (module doc).
fn plate_events(job: &EventsJob) -> Result<Vec<Event>> {
    let loads = talus_osim::setup::ExternalLoads::read(&job.external_loads)
        .with_context(|| format!("reading {}", job.external_loads.display()))?;
    let grf =
        talus_io::read_sto(&job.grf).with_context(|| format!("reading {}", job.grf.display()))?;
    let mut out = Vec::new();
    for f in &loads.forces {
        let side = side_of(&f.applied_to_body).ok_or_else(|| {
            anyhow!(
                "{}:{}: ExternalForce '{}' is applied to '{}', which does not end in _r or _l: its foot is not known",
                job.external_loads.display(),
                f.line,
                f.name,
                f.applied_to_body
            )
        })?;
        let id = f.force_identifier.as_deref().ok_or_else(|| {
            anyhow!(
                "{}:{}: ExternalForce '{}' has no force_identifier",
                job.external_loads.display(),
                f.line,
                f.name
            )
        })?;
        let column = format!("{id}y");
        let fy = grf.column(&column).ok_or_else(|| {
            anyhow!(
                "{}: no column '{column}' (the vertical force of ExternalForce '{}')",
                job.grf.display(),
                f.name
            )
        })?;
        out.extend(events::plate_events(
            &grf.time,
            &fy,
            job.threshold,
            side,
            &f.name,
        ));
    }
    Ok(out)
}

/// Zeni's events of both feet from the marker trial.
fn marker_events(path: &Path, names: &[String; 5]) -> Result<Vec<Event>> {
    let trc = talus_io::read_trc(path).with_context(|| format!("reading {}", path.display()))?;
    let m = trc
        .to_markers(&path.display().to_string())
        .with_context(|| format!("reading {}", path.display()))?;
    let find = |n: &String| {
        m.find(n)
            .ok_or_else(|| anyhow!("{}: no marker '{n}'", path.display()))
    };
    let sacrum = find(&names[0])?;
    let mut out = events::zeni_events(&m, find(&names[1])?, find(&names[3])?, sacrum, Side::Right);
    out.extend(events::zeni_events(
        &m,
        find(&names[2])?,
        find(&names[4])?,
        sacrum,
        Side::Left,
    ));
    Ok(out)
}

/// The events table: one row per event, in time order.
fn table(evs: &[Event]) -> String {
    let mut s = String::from("time\tside\tevent\tsource\n");
    for e in evs {
        let side = match e.side {
            Side::Left => "left",
            Side::Right => "right",
        };
        let kind = match e.kind {
            events::EventKind::FootStrike => "foot_strike",
            events::EventKind::FootOff => "foot_off",
        };
        s.push_str(&format!("{:.6}\t{side}\t{kind}\t{}\n", e.time, e.source));
    }
    s
}

/// `talus events` (module doc).
///
/// # Errors
/// An input that cannot be read, a plate whose foot or columns are not known, a marker name
/// the trial lacks; an output the plan refuses.
pub fn run(job: &EventsJob, g: Global) -> Result<Summary> {
    let mut sum = Summary::new("events");
    sum.files = FilePlan::new();
    sum.files
        .input("GRF", &job.grf)
        .input("external loads", &job.external_loads);
    if let Some(m) = &job.markers {
        sum.files.input("markers", m);
    }
    sum.files.output("events", &job.out);
    sum.files.check(g.force)?;
    if g.dry_run {
        return Ok(sum);
    }
    sum.step("plates");
    let plates = plate_events(job)?;
    let markers = match &job.markers {
        Some(p) => {
            sum.step("markers");
            marker_events(p, &job.names)?
        }
        None => Vec::new(),
    };
    let all = events::combine(&plates, &markers, SAME_EVENT_S);
    let mut out = Outputs::new(&sum.files)?;
    out.commented_text(&job.out, &table(&all))?;
    out.commit()?;
    let from_markers = all.len() - plates.len();
    sum.line(format!(
        "{} events: {} from the plates (threshold {} N), {} from the markers (Zeni) where no plate saw the foot",
        all.len(),
        plates.len(),
        job.threshold,
        from_markers
    ));
    sum.figure("events", all.len() as f64);
    sum.figure("plate_events", plates.len() as f64);
    Ok(sum)
}
