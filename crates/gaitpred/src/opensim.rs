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

use crate::results::{muscle_short_names, write_atomic, FullCycle};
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
    /// An error naming `path`, the data row (1-based) and column `time` unless the times
    /// increase strictly.
    pub fn check_increasing_times(&self, path: &Path) -> Result<(), Error> {
        for k in 1..self.times.len() {
            if self.times[k].partial_cmp(&self.times[k - 1]) != Some(std::cmp::Ordering::Greater) {
                return Err(Error::data(
                    path,
                    Some(k + 1),
                    Some("time"),
                    format!("{} does not increase", self.times[k]),
                ));
            }
        }
        Ok(())
    }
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

/// The joint of coordinate `c` of the paper's naming (`ground_trunk` for the root and trunk;
/// `mtp_<s>` for the toes skeleton's metatarsophalangeal joints).
fn joint_of(coordinate: &str) -> String {
    for (prefix, joint) in [
        ("hip_flexion_", "hip_"),
        ("knee_flexion_", "knee_"),
        ("ankle_dorsiflexion_", "ankle_"),
        ("mtp_dorsiflexion_", "mtp_"),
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
        rows: c
            .states
            .iter()
            .map(|x| {
                let mut r = Vec::new();
                for foot in model.foot_forces(&x[..nq], &x[nq..2 * nq]) {
                    let (f, px, tz) = point_and_torque(&foot.points);
                    r.extend([f[0], f[1], 0.0, px, 0.0, 0.0, 0.0, 0.0, tz]);
                }
                r
            })
            .collect(),
    };
    [motion, states, controls, grf]
}

/// A foot's point forces as one force `[fx, fy]` at `(px, 0)` on the ground line plus a free
/// torque `tz` about z: `px = sum x_i fy_i / sum fy_i` (the centre of pressure; the mean x of
/// the points while the foot carries less than 1e-6 N), `tz = sum (x_i - px) fy_i - y_i fx_i`, so
/// force and moment about any point equal those of the point forces exactly (the points sit
/// slightly below the ground, so `tz` is not zero).
fn point_and_torque(points: &[([f64; 2], [f64; 2])]) -> ([f64; 2], f64, f64) {
    let fx: f64 = points.iter().map(|(_, f)| f[0]).sum();
    let fy: f64 = points.iter().map(|(_, f)| f[1]).sum();
    let px = if fy.abs() > 1e-6 {
        points.iter().map(|(p, f)| p[0] * f[1]).sum::<f64>() / fy
    } else {
        points.iter().map(|(p, _)| p[0]).sum::<f64>() / points.len().max(1) as f64
    };
    let tz = points
        .iter()
        .map(|(p, f)| (p[0] - px) * f[1] - p[1] * f[0])
        .sum();
    ([fx, fy], px, tz)
}

/// The ExternalLoads XML that applies `grf.mot` to the feet: per `(side, body)` the leg's load
/// on that body (the paper's `foot_r`, `foot_l`; for the foot with toes the hindfoot carries the
/// whole foot's load, which leaves hip, knee and ankle moments unchanged, as every load beyond
/// the ankle reaches it through the same chain, but makes the MTP moment meaningless); point and
/// force expressed in the ground frame.
pub fn external_loads_xml(feet: &[(String, String)]) -> String {
    let mut s = String::from(
        "<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n<OpenSimDocument Version=\"40000\">\n\
         \t<ExternalLoads name=\"externalloads\">\n\t\t<objects>\n",
    );
    for (side, body) in feet {
        s += &format!(
            "\t\t\t<ExternalForce name=\"grf_{side}\">\n\
             \t\t\t\t<applied_to_body>{body}</applied_to_body>\n\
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

/// Writes the storage files, `gaitpred.osim` ([`osim_model`]) and `external_loads.xml` into
/// `dir`.
pub fn write_opensim<S: Skeleton, M: Muscle, P: MusclePath, C: ContactModel>(
    model: &GaitModel<S, M, P, C>,
    c: &FullCycle,
    dir: &Path,
) -> Result<(), Error> {
    let [motion, states, controls, grf] = storages(model, c);
    for (file, st) in [
        ("motion.mot", motion),
        ("states.sto", states),
        ("controls.sto", controls),
        ("grf.mot", grf),
    ] {
        let p = dir.join(file);
        write_atomic(&p, st.to_text().as_bytes()).map_err(Error::io("write", &p))?;
    }
    let (osim, _) = osim_model(model)?;
    let p = dir.join("gaitpred.osim");
    write_atomic(&p, osim.as_bytes()).map_err(Error::io("write", &p))?;
    let bodies = model.skeleton.body_names();
    let feet: Vec<(String, String)> = model
        .layout()
        .legs
        .iter()
        .map(|l| (l.side.clone(), bodies[l.contact_bodies[0]].clone()))
        .collect();
    let p = dir.join("external_loads.xml");
    write_atomic(&p, external_loads_xml(&feet).as_bytes()).map_err(Error::io("write", &p))
}

/// One joint of the exported model: the child body, its parent (`None`: ground), the joint's
/// location and orientation in the parent frame, and its coordinates with the sign of each.
struct ExportJoint {
    name: String,
    child: usize,
    parent: Option<usize>,
    location: [f64; 2],
    orientation: f64,
    /// `(coordinate, sign)`: rotations (the child turns by `sign q` about z).
    rotation: Option<(usize, f64)>,
    /// `(coordinate, axis)`: root translations along world x (`0`) or y (`1`).
    translations: Vec<(usize, usize)>,
}

/// The skeleton's joint tree, found from its kinematics: each body's parent is the body moved by
/// all its coordinates but one; that one is the joint's (a rotation: the child's angle is the
/// parent's plus `+-q`); the root is moved by the root translations (along world x and y) and
/// one rotation. Errors for skeletons that are not such a tree (e.g. a translation between
/// bodies, or a joint whose location moves in its parent).
fn joint_tree<S: Skeleton>(sk: &S, translations: &[usize]) -> Result<Vec<ExportJoint>, Error> {
    let n = sk.n_dof();
    let names = sk.body_names();
    let coords = sk.coordinate_names();
    let bad = |m: String| Error::Model(format!("OpenSim export: {m}"));
    let zero = vec![0.0; n];
    let generic: Vec<f64> = (0..n).map(|i| 0.1 + 0.037 * i as f64).collect();
    let s0 = sk.body_states(&zero, &zero);
    let sg = sk.body_states(&generic, &zero);
    let moved: Vec<Vec<usize>> = sg
        .iter()
        .map(|b| {
            (0..n)
                .filter(|&k| {
                    b.angle_jacobian[k] != 0.0
                        || b.origin.jacobian[0][k] != 0.0
                        || b.origin.jacobian[1][k] != 0.0
                })
                .collect()
        })
        .collect();
    let mut joints = Vec::new();
    for (b, set) in moved.iter().enumerate() {
        let parent = (0..names.len()).find(|&p| {
            p != b && moved[p].len() + 1 == set.len() && moved[p].iter().all(|k| set.contains(k))
        });
        match parent {
            None => {
                // the root: translations along x and y, one rotation
                let rot: Vec<usize> = set
                    .iter()
                    .copied()
                    .filter(|k| !translations.contains(k))
                    .collect();
                if rot.len() != 1 || set.len() != translations.len() + 1 {
                    return Err(bad(format!(
                        "body {} has no parent and is not the root (moved by {:?})",
                        names[b],
                        set.iter().map(|&k| &coords[k]).collect::<Vec<_>>()
                    )));
                }
                let mut tr = Vec::new();
                for &k in translations {
                    let axis = (0..2)
                        .find(|&a| (sg[b].origin.jacobian[a][k] - 1.0).abs() < 1e-12)
                        .ok_or_else(|| {
                            bad(format!(
                                "{} does not move {} along x or y",
                                coords[k], names[b]
                            ))
                        })?;
                    tr.push((k, axis));
                }
                let sign = sg[b].angle_jacobian[rot[0]];
                joints.push(ExportJoint {
                    name: joint_of(&coords[rot[0]]),
                    child: b,
                    parent: None,
                    location: [0.0; 2],
                    orientation: s0[b].angle,
                    rotation: Some((rot[0], sign)),
                    translations: tr,
                });
            }
            Some(p) => {
                let own = *set
                    .iter()
                    .find(|k| !moved[p].contains(k))
                    .expect("one more");
                let rel: Vec<f64> = (0..n)
                    .map(|k| sg[b].angle_jacobian[k] - sg[p].angle_jacobian[k])
                    .collect();
                let sign = rel[own];
                if translations.contains(&own)
                    || sign.abs() != 1.0
                    || (0..n).any(|k| k != own && rel[k] != 0.0)
                {
                    return Err(bad(format!(
                        "{} is not a revolute joint between {} and {}",
                        coords[own], names[p], names[b]
                    )));
                }
                // the child's origin, in the parent frame, at zero and at a generic pose
                let local = |st: &[lowlimb_dyn::BodyState<f64>]| {
                    let d = [
                        st[b].origin.position[0] - st[p].origin.position[0],
                        st[b].origin.position[1] - st[p].origin.position[1],
                    ];
                    let (s, c) = st[p].angle.sin_cos();
                    [c * d[0] + s * d[1], -s * d[0] + c * d[1]]
                };
                let (l0, lg) = (local(&s0), local(&sg));
                if (l0[0] - lg[0]).abs() > 1e-9 || (l0[1] - lg[1]).abs() > 1e-9 {
                    return Err(bad(format!(
                        "the joint of {} moves in {}'s frame",
                        names[b], names[p]
                    )));
                }
                joints.push(ExportJoint {
                    name: joint_of(&coords[own]),
                    child: b,
                    parent: Some(p),
                    location: l0,
                    orientation: s0[b].angle - s0[p].angle,
                    rotation: Some((own, sign)),
                    translations: Vec::new(),
                });
            }
        }
    }
    let mut seen = std::collections::HashSet::new();
    for j in &joints {
        if !seen.insert(j.name.clone()) {
            return Err(bad(format!("two joints named {}", j.name)));
        }
    }
    // parents before children
    joints.sort_by_key(|j| moved[j.child].len());
    Ok(joints)
}

/// `a b c` of three numbers, full precision.
fn vec3(a: f64, b: f64, c: f64) -> String {
    format!("{a:?} {b:?} {c:?}")
}

/// A `TransformAxis` of a `CustomJoint`.
fn transform_axis(name: &str, coordinate: Option<(&str, f64)>, axis: &str) -> String {
    match coordinate {
        Some((c, slope)) => format!(
            "<TransformAxis name=\"{name}\"><coordinates>{c}</coordinates><axis>{axis}</axis>\
             <LinearFunction name=\"function\"><coefficients>{slope:?} 0</coefficients>\
             </LinearFunction></TransformAxis>\n"
        ),
        None => format!(
            "<TransformAxis name=\"{name}\"><coordinates></coordinates><axis>{axis}</axis>\
             <Constant name=\"function\"><value>0</value></Constant></TransformAxis>\n"
        ),
    }
}

/// The model as an OpenSim 4 model (`gaitpred.osim`): bodies with the skeleton's mass, centre
/// of mass and moment of inertia (`Izz`; `Ixx = Iyy = Izz`, which a planar model never uses);
/// a `CustomJoint` per joint with the skeleton's coordinate names, signs and ranges (the root:
/// rotation about z, then translations along ground x and y); each muscle as a
/// `Millard2012EquilibriumMuscle` with the model's `F_max`, `L_ceopt`, `L_slack` (no
/// pennation, OpenSim's curves and its default 10 `L_ceopt/s`) on a `FunctionBasedPath` whose
/// length is the muscle's own path, `L(q) = L(0) + sum_j (dL/dq_j) q_j` over its leg's hip, knee
/// and ankle (so OpenSim's moment arms equal ours; paths not linear in the angles are written as
/// their tangent at zero, and the largest length difference at the joint-range corners is
/// returned); a sphere (5 mm) at every contact point and the ground as a half space, for
/// display. Gravity as the skeleton's. Passive joint moments are not part of the file: OpenSim's
/// inverse dynamics on it returns the net joint moment (muscle plus passive).
pub fn osim_model<S: Skeleton, M: Muscle, P: MusclePath, C: ContactModel>(
    model: &GaitModel<S, M, P, C>,
) -> Result<(String, f64), Error> {
    let sk = &model.skeleton;
    let l = model.layout();
    let n = l.n_dof;
    let coords = sk.coordinate_names();
    let names = sk.body_names();
    let bounds = sk.coordinate_bounds();
    let joints = joint_tree(sk, &l.root_translations)?;
    let mut x = format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n<OpenSimDocument Version=\"40000\">\n\
         <Model name=\"gaitpred\">\n\
         <credits>gaitpred {}: 2D lower-limb model (7 segments, 16 Hill muscles) exported from \
         its own kinematics and muscle paths</credits>\n\
         <length_units>meters</length_units>\n<force_units>N</force_units>\n\
         <gravity>{}</gravity>\n<Ground name=\"ground\"/>\n<BodySet name=\"bodyset\"><objects>\n",
        env!("CARGO_PKG_VERSION"),
        vec3(0.0, -sk.gravity_m_s2(), 0.0)
    );
    for (b, name) in names.iter().enumerate() {
        let (m, com, i) = sk.body_inertia(b);
        x += &format!(
            "<Body name=\"{name}\"><mass>{m:?}</mass><mass_center>{}</mass_center>\
             <inertia>{} 0 0 0</inertia></Body>\n",
            vec3(com[0], com[1], 0.0),
            vec3(i, i, i)
        );
    }
    x += "</objects></BodySet>\n<JointSet name=\"jointset\"><objects>\n";
    for j in &joints {
        let parent = j
            .parent
            .map_or("/ground".to_string(), |p| format!("/bodyset/{}", names[p]));
        let pname = j.parent.map_or("ground".to_string(), |p| names[p].clone());
        let mut cs: Vec<usize> = j.rotation.iter().map(|r| r.0).collect();
        cs.extend(j.translations.iter().map(|t| t.0));
        x += &format!("<CustomJoint name=\"{}\">\n", j.name);
        x += &format!(
            "<socket_parent_frame>{pname}_offset</socket_parent_frame>\
             <socket_child_frame>{}_offset</socket_child_frame>\n<coordinates>\n",
            names[j.child]
        );
        for &c in &cs {
            let (lo, hi) = bounds[c][0];
            x += &format!(
                "<Coordinate name=\"{}\"><default_value>0</default_value>\
                 <range>{lo:?} {hi:?}</range><clamped>false</clamped><locked>false</locked>\
                 </Coordinate>\n",
                coords[c]
            );
        }
        x += &format!(
            "</coordinates>\n<frames>\n\
             <PhysicalOffsetFrame name=\"{pname}_offset\"><socket_parent>{parent}</socket_parent>\
             <translation>{}</translation><orientation>{}</orientation></PhysicalOffsetFrame>\n\
             <PhysicalOffsetFrame name=\"{}_offset\"><socket_parent>/bodyset/{}</socket_parent>\
             <translation>0 0 0</translation><orientation>0 0 0</orientation>\
             </PhysicalOffsetFrame>\n</frames>\n<SpatialTransform>\n",
            vec3(j.location[0], j.location[1], 0.0),
            vec3(0.0, 0.0, j.orientation),
            names[j.child],
            names[j.child]
        );
        let rot = j.rotation.map(|(c, s)| (coords[c].as_str(), s));
        x += &transform_axis("rotation1", rot, "0 0 1");
        x += &transform_axis("rotation2", None, "1 0 0");
        x += &transform_axis("rotation3", None, "0 1 0");
        let along = |a: usize| {
            j.translations
                .iter()
                .find(|t| t.1 == a)
                .map(|t| (coords[t.0].as_str(), 1.0))
        };
        x += &transform_axis("translation1", along(0), "1 0 0");
        x += &transform_axis("translation2", along(1), "0 1 0");
        x += &transform_axis("translation3", None, "0 0 1");
        x += "</SpatialTransform>\n</CustomJoint>\n";
    }
    x += "</objects></JointSet>\n<ForceSet name=\"forceset\"><objects>\n";
    let short = muscle_short_names(model);
    let joint_path = |c: usize| format!("/jointset/{}/{}", joint_of(&coords[c]), coords[c]);
    let mut worst: f64 = 0.0;
    for i in 0..l.n_muscles() {
        let leg = l.leg_of(i);
        let name = format!("{}_{}", short[i % l.muscles_per_leg], leg.side);
        let js = l.angles_of(i);
        let pm = model.muscle(i);
        let l0 = model.muscle_lengths(&vec![0.0; n])[i];
        let mut arms = [0.0; 3];
        pm.path.moment_arms(&[0.0; 3], &mut arms);
        // dL/dq_j = -r_j; OpenSim's coefficients: constant, then the last input's first
        let coef = [l0, -arms[2], -arms[1], -arms[0]];
        // the tangent against the path at the corners of the joint ranges
        for corner in 0..8 {
            let mut q = vec![0.0; n];
            for (b, &j) in js.iter().enumerate() {
                let (lo, hi) = bounds[j][0];
                q[j] = if corner & (1 << b) == 0 { lo } else { hi };
            }
            let lin = l0 - (0..3).map(|b| arms[b] * q[js[b]]).sum::<f64>();
            worst = worst.max((model.muscle_lengths(&q)[i] - lin).abs());
        }
        x += &format!(
            "<Millard2012EquilibriumMuscle name=\"{name}\">\n<FunctionBasedPath name=\"path\">\
             <coordinate_paths>{} {} {}</coordinate_paths><length_function>\
             <MultivariatePolynomialFunction><coefficients>{:?} {:?} {:?} {:?}</coefficients>\
             <dimension>3</dimension><order>1</order></MultivariatePolynomialFunction>\
             </length_function></FunctionBasedPath>\n\
             <max_isometric_force>{:?}</max_isometric_force>\
             <optimal_fiber_length>{:?}</optimal_fiber_length>\
             <tendon_slack_length>{:?}</tendon_slack_length>\
             <pennation_angle_at_optimal>0</pennation_angle_at_optimal>\
             <max_contraction_velocity>10</max_contraction_velocity>\n\
             </Millard2012EquilibriumMuscle>\n",
            joint_path(js[0]),
            joint_path(js[1]),
            joint_path(js[2]),
            coef[0],
            coef[1],
            coef[2],
            coef[3],
            pm.muscle.max_isometric_force_n(),
            pm.muscle.optimal_fiber_length_m(),
            pm.muscle.tendon_slack_length_m(),
        );
    }
    x += "</objects></ForceSet>\n<ContactGeometrySet name=\"contactgeometryset\"><objects>\n\
          <ContactHalfSpace name=\"floor\"><socket_frame>/ground</socket_frame>\
          <location>0 0 0</location><orientation>0 0 -1.5707963267948966</orientation>\
          </ContactHalfSpace>\n";
    for leg in &l.legs {
        for (slot, &b) in leg.contact_bodies.iter().enumerate() {
            for (k, p) in model.contact.points_on(slot).iter().enumerate() {
                x += &format!(
                    "<ContactSphere name=\"{}_point_{k}\"><socket_frame>/bodyset/{}</socket_frame>\
                     <location>{}</location><orientation>0 0 0</orientation>\
                     <radius>0.005</radius></ContactSphere>\n",
                    names[b],
                    names[b],
                    vec3(p[0], p[1], 0.0)
                );
            }
        }
    }
    x += "</objects></ContactGeometrySet>\n</Model>\n</OpenSimDocument>\n";
    Ok((x, worst))
}
