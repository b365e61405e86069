//! OpenSim storage files of a result: `motion.mot` (coordinates, degrees), `states.sto`
//! (coordinate values and speeds, activations, normalised fibre lengths, under OpenSim's state
//! paths), `controls.sto` (excitations) and `grf.mot` (force, centre of pressure and torque per
//! foot, as OpenSim's external loads read them), and a reader for such files.
//!
//! Format (OpenSim's storage, version 1): a name line, `version=1`, `nRows=`, `nColumns=`
//! (the time column included), `inDegrees=yes|no`, `endheader`, a tab-separated header row
//! starting with `time`, then one row per time.
//!
//! Names: the paper's model has the joints `ground_trunk` (`hip_x`, `hip_y`, `trunk_angle`),
//! `hip_<s>`, `knee_<s>`, `ankle_<s>` (`<s>` = `r`, `l`); a coordinate's state is
//! `/jointset/<joint>/<coordinate>/value` and `/speed`, a muscle's
//! `/forceset/<muscle>_<s>/activation` and `/normalized_fiber_length` (OpenSim's
//! normalised fibre length, `L_ce / L_ceopt`), its control `/forceset/<muscle>_<s>`. Signs:
//! OpenSim's knee angle is negative in flexion in most models; here the coordinates keep this
//! project's signs (flexion positive, docs/model.md), which the model file would declare.

use std::collections::BTreeMap;
use std::path::Path;

use contact::ContactModel;
use gait::model::GaitModel;
use lowlimb_dyn::Skeleton;
use musculo_core::{Muscle, MusclePath};

use crate::results::{muscle_short_names, write_atomic, Derived, FullCycle};
use crate::Error;

/// A storage file in memory: header values, column labels (after `time`), times and rows.
#[derive(Clone, Debug, PartialEq)]
pub struct Storage {
    /// The name line.
    pub name: String,
    /// Whether angles are in degrees (`inDegrees`).
    pub in_degrees: bool,
    /// Column labels after `time`.
    pub labels: Vec<String>,
    /// Times (s).
    pub times: Vec<f64>,
    /// One row of values per time.
    pub rows: Vec<Vec<f64>>,
}

impl Storage {
    /// The file text.
    pub fn to_text(&self) -> String {
        let mut s = format!(
            "{}\nversion=1\nnRows={}\nnColumns={}\ninDegrees={}\nendheader\ntime",
            self.name,
            self.rows.len(),
            self.labels.len() + 1,
            if self.in_degrees { "yes" } else { "no" }
        );
        for l in &self.labels {
            s.push('\t');
            s += l;
        }
        s.push('\n');
        for (t, row) in self.times.iter().zip(&self.rows) {
            s += &format!("{t:.9e}");
            for v in row {
                s += &format!("\t{v:.9e}");
            }
            s.push('\n');
        }
        s
    }

    /// The column `label`, if present.
    pub fn column(&self, label: &str) -> Option<Vec<f64>> {
        let i = self.labels.iter().position(|l| l == label)?;
        Some(self.rows.iter().map(|r| r[i]).collect())
    }
}

/// Reads a storage file (`.mot`, `.sto`); errors name the file, the line and the reason.
pub fn read_storage(path: &Path) -> Result<Storage, Error> {
    let text = std::fs::read_to_string(path).map_err(Error::io("read", path))?;
    let bad = |row: Option<usize>, reason: String| Error::data(path, row, None, reason);
    let mut lines = text.lines().enumerate();
    let name = lines
        .next()
        .map(|(_, l)| l.trim().to_string())
        .ok_or_else(|| bad(None, "empty file".into()))?;
    let mut header = BTreeMap::new();
    for (i, line) in lines.by_ref() {
        let line = line.trim();
        if line == "endheader" {
            break;
        }
        if let Some((k, v)) = line.split_once('=') {
            header.insert(k.trim().to_string(), v.trim().to_string());
        } else if !line.is_empty() {
            return Err(bad(
                Some(i + 1),
                format!("header line '{line}' is not key=value"),
            ));
        }
    }
    let (_, labels_line) = lines
        .next()
        .ok_or_else(|| bad(None, "no column labels after endheader".into()))?;
    let mut labels: Vec<String> = labels_line
        .split('\t')
        .map(|s| s.trim().to_string())
        .collect();
    if labels.first().map(String::as_str) != Some("time") {
        return Err(bad(None, "the first column is not 'time'".into()));
    }
    labels.remove(0);
    let mut times = Vec::new();
    let mut rows = Vec::new();
    for (i, line) in lines {
        if line.trim().is_empty() {
            continue;
        }
        let vals: Result<Vec<f64>, _> = line.split('\t').map(|c| c.trim().parse::<f64>()).collect();
        let vals = vals.map_err(|_| bad(Some(i + 1), "a value is not a number".into()))?;
        if vals.len() != labels.len() + 1 {
            return Err(bad(
                Some(i + 1),
                format!("{} values, {} columns", vals.len(), labels.len() + 1),
            ));
        }
        times.push(vals[0]);
        rows.push(vals[1..].to_vec());
    }
    let n_rows: Option<usize> = header.get("nRows").and_then(|v| v.parse().ok());
    if n_rows.is_some_and(|n| n != rows.len()) {
        return Err(bad(
            None,
            format!("nRows = {} but {} rows", n_rows.unwrap_or(0), rows.len()),
        ));
    }
    Ok(Storage {
        name,
        in_degrees: header.get("inDegrees").is_some_and(|v| v == "yes"),
        labels,
        times,
        rows,
    })
}

/// The joint of coordinate `c` of the paper's naming (`ground_trunk` for the root and trunk).
fn joint_of(coordinate: &str) -> String {
    for (prefix, joint) in [
        ("hip_flexion_", "hip_"),
        ("knee_flexion_", "knee_"),
        ("ankle_dorsiflexion_", "ankle_"),
    ] {
        if let Some(side) = coordinate.strip_prefix(prefix) {
            return format!("{joint}{side}");
        }
    }
    "ground_trunk".into()
}

/// The storage files of a result: `[motion.mot, states.sto, controls.sto, grf.mot]`.
pub fn storages<S: Skeleton, M: Muscle, P: MusclePath, C: ContactModel>(
    model: &GaitModel<S, M, P, C>,
    c: &FullCycle,
    d: &Derived,
) -> [Storage; 4] {
    let l = model.layout();
    let nq = l.n_dof;
    let coords = model.skeleton_coordinate_names();
    let translations = l.root_translations.clone();
    let names = muscle_short_names(model);
    let muscles: Vec<String> = l
        .legs
        .iter()
        .flat_map(|leg| names.iter().map(move |m| format!("{m}_{}", leg.side)))
        .collect();
    let motion = Storage {
        name: "motion".into(),
        in_degrees: true,
        labels: coords.clone(),
        times: c.times.clone(),
        rows: c
            .states
            .iter()
            .map(|x| {
                (0..nq)
                    .map(|j| {
                        if translations.contains(&j) {
                            x[j]
                        } else {
                            x[j].to_degrees()
                        }
                    })
                    .collect()
            })
            .collect(),
    };
    let mut labels: Vec<String> = Vec::new();
    for cname in &coords {
        labels.push(format!("/jointset/{}/{cname}/value", joint_of(cname)));
        labels.push(format!("/jointset/{}/{cname}/speed", joint_of(cname)));
    }
    for m in &muscles {
        labels.push(format!("/forceset/{m}/activation"));
        labels.push(format!("/forceset/{m}/normalized_fiber_length"));
    }
    let states = Storage {
        name: "states".into(),
        in_degrees: false,
        labels,
        times: c.times.clone(),
        rows: c
            .states
            .iter()
            .map(|x| {
                let mut r = Vec::new();
                for j in 0..nq {
                    r.push(x[j]);
                    r.push(x[l.qd() + j]);
                }
                for i in 0..muscles.len() {
                    r.push(x[l.act() + i]);
                    r.push(x[l.lce() + i]);
                }
                r
            })
            .collect(),
    };
    let controls = Storage {
        name: "controls".into(),
        in_degrees: false,
        labels: muscles.iter().map(|m| format!("/forceset/{m}")).collect(),
        times: c.times.clone(),
        rows: c.controls.clone(),
    };
    let mut glabels = Vec::new();
    for leg in &l.legs {
        let s = &leg.side;
        for a in ["vx", "vy", "vz"] {
            glabels.push(format!("ground_force_{s}_{a}"));
        }
        for a in ["px", "py", "pz"] {
            glabels.push(format!("ground_force_{s}_{a}"));
        }
        for a in ["x", "y", "z"] {
            glabels.push(format!("ground_torque_{s}_{a}"));
        }
    }
    let grf = Storage {
        name: "grf".into(),
        in_degrees: false,
        labels: glabels,
        times: c.times.clone(),
        rows: (0..c.states.len())
            .map(|k| {
                let mut r = Vec::new();
                for s in 0..l.legs.len().min(2) {
                    let f = d.grf_n[s][k];
                    // An unloaded foot: no force, the centre of pressure at the origin.
                    let cop = d.cop_x_m[k][s];
                    let px = if cop.is_nan() { 0.0 } else { cop };
                    r.extend([f[0], f[1], 0.0, px, 0.0, 0.0, 0.0, 0.0, 0.0]);
                }
                r
            })
            .collect(),
    };
    [motion, states, controls, grf]
}

/// The ExternalLoads XML that applies `grf.mot` to the feet (`foot_r`, `foot_l` bodies; point
/// and force expressed in the ground frame).
pub fn external_loads_xml(sides: &[String]) -> String {
    let mut s = String::from(
        "<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n<OpenSimDocument Version=\"40000\">\n\
         \t<ExternalLoads name=\"externalloads\">\n\t\t<objects>\n",
    );
    for side in sides {
        s += &format!(
            "\t\t\t<ExternalForce name=\"grf_{side}\">\n\
             \t\t\t\t<applied_to_body>foot_{side}</applied_to_body>\n\
             \t\t\t\t<force_expressed_in_body>ground</force_expressed_in_body>\n\
             \t\t\t\t<point_expressed_in_body>ground</point_expressed_in_body>\n\
             \t\t\t\t<force_identifier>ground_force_{side}_v</force_identifier>\n\
             \t\t\t\t<point_identifier>ground_force_{side}_p</point_identifier>\n\
             \t\t\t\t<torque_identifier>ground_torque_{side}_</torque_identifier>\n\
             \t\t\t\t<data_source_name>grf.mot</data_source_name>\n\
             \t\t\t</ExternalForce>\n"
        );
    }
    s += "\t\t</objects>\n\t\t<datafile>grf.mot</datafile>\n\t</ExternalLoads>\n</OpenSimDocument>\n";
    s
}

/// Writes the storage files and `external_loads.xml` into `dir`.
pub fn write_opensim<S: Skeleton, M: Muscle, P: MusclePath, C: ContactModel>(
    model: &GaitModel<S, M, P, C>,
    c: &FullCycle,
    d: &Derived,
    dir: &Path,
) -> Result<(), Error> {
    let [motion, states, controls, grf] = storages(model, c, d);
    for (file, st) in [
        ("motion.mot", motion),
        ("states.sto", states),
        ("controls.sto", controls),
        ("grf.mot", grf),
    ] {
        let p = dir.join(file);
        write_atomic(&p, st.to_text().as_bytes()).map_err(Error::io("write", &p))?;
    }
    let sides: Vec<String> = model.layout().legs.iter().map(|l| l.side.clone()).collect();
    let p = dir.join("external_loads.xml");
    write_atomic(&p, external_loads_xml(&sides).as_bytes()).map_err(Error::io("write", &p))
}
