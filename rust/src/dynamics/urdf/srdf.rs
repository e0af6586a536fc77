//! What an SRDF adds to a model for walking: its named reference configurations
//! (`<group_state>`, such as `half_sitting`) and its rotor parameters (`<rotor_params>`), read
//! as Pinocchio reads them (`pinocchio::srdf::loadReferenceConfigurations`,
//! `loadRotorParameters`; cross-checked in `tests/test_robot_defaults.py`):
//!
//! * every `<group_state>` directly under `<robot>` is one configuration (nq), starting from
//!   the neutral one; a state named twice keeps the first;
//! * each `<joint name value>` sets that joint: one number a one-DoF joint (a continuous
//!   joint's angle becomes (cos θ, sin θ)), seven the free flyer (`root_joint`); a joint the
//!   model does not have is skipped (SRDFs often serve several variants of a robot); a joint
//!   named twice takes the last value;
//! * a value of the wrong count or not a number leaves the joint neutral, with a note (Pinocchio
//!   prints the same complaint);
//! * the free flyer's quaternion is normalized (Pinocchio keeps it as written), with a note
//!   when it was not unit.
//!
//! Values outside the joints' limits are kept as written (Pinocchio does too); a robot built
//! from them clamps them ([`crate::robot`]). Everything else of the SRDF (groups, end
//! effectors, disabled collisions) is not read.

use std::path::Path;

use roxmltree::{Document, Node, ParsingOptions};

use super::super::configuration::neutral;
use super::super::model::{JointKind, Model};
use crate::error::{Error, Result};

/// Largest SRDF file read [bytes].
pub const MAX_SRDF_BYTES: u64 = 16 << 20;

/// Rotor parameters of one joint (`<rotor_params><joint name mass gear_ratio/>`).
#[derive(Debug, Clone, PartialEq)]
pub struct Rotor {
    /// The joint.
    pub joint: String,
    /// Rotor inertia about its axis [kg·m²] (the attribute is called `mass`).
    pub inertia: f64,
    /// Gear ratio (motor turns per joint turn).
    pub gear_ratio: f64,
}

impl Rotor {
    /// The rotor's inertia reflected through the gear: inertia × ratio² [kg·m²].
    pub fn armature(&self) -> f64 {
        self.inertia * self.gear_ratio * self.gear_ratio
    }
}

/// What an SRDF says about a model.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Srdf {
    /// The robot's name in the file.
    pub name: String,
    /// Reference configurations (nq each), in file order.
    pub configurations: Vec<(String, Vec<f64>)>,
    /// Rotor parameters of the model's joints.
    pub rotors: Vec<Rotor>,
    /// What was read past, each naming the element.
    pub notes: Vec<String>,
}

impl Srdf {
    /// The configuration named `name`.
    pub fn configuration(&self, name: &str) -> Option<&[f64]> {
        self.configurations
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, q)| q.as_slice())
    }
}

fn bad(message: String) -> Error {
    Error::InvalidModel(message)
}

/// Reads an SRDF file for `model`.
pub fn srdf_from_file(model: &Model, path: &Path) -> Result<Srdf> {
    let shown = path.display();
    let size = std::fs::metadata(path)
        .map_err(|e| Error::InvalidArgument(format!("cannot read the SRDF {shown}: {e}")))?
        .len();
    if size > MAX_SRDF_BYTES {
        return Err(bad(format!(
            "the SRDF {shown} has {size} bytes; at most {MAX_SRDF_BYTES}"
        )));
    }
    let text = std::fs::read_to_string(path)
        .map_err(|e| Error::InvalidArgument(format!("cannot read the SRDF {shown}: {e}")))?;
    srdf_from_str(model, &text).map_err(|e| match e {
        Error::InvalidModel(m) => bad(format!("{shown}: {m}")),
        e => e,
    })
}

/// Reads SRDF text for `model` (see the module doc).
pub fn srdf_from_str(model: &Model, text: &str) -> Result<Srdf> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    // Blank lines before the declaration: XML refuses them, Pinocchio's reader does not.
    let text = if text.trim_start().starts_with("<?xml") {
        text.trim_start()
    } else {
        text
    };
    let options = ParsingOptions {
        allow_dtd: true,
        nodes_limit: 5_000_000,
    };
    let doc = Document::parse_with_options(text, options)
        .map_err(|e| bad(format!("not a valid SRDF document: {e}")))?;
    let root = doc.root_element();
    if root.tag_name().name() != "robot" {
        return Err(bad(format!(
            "not an SRDF document: the root element is <{}>, not <robot>",
            root.tag_name().name()
        )));
    }
    let mut out = Srdf {
        name: root.attribute("name").unwrap_or_default().to_string(),
        ..Default::default()
    };
    for state in children(root, "group_state") {
        let Some(name) = state.attribute("name") else {
            out.notes.push(format!(
                "a <group_state> at line {} has no name; it is skipped",
                line(state)
            ));
            continue;
        };
        if out.configurations.iter().any(|(n, _)| n == name) {
            out.notes.push(format!(
                "group_state {name:?} is given twice; the first is kept"
            ));
            continue;
        }
        let q = configuration(model, state, name, &mut out.notes);
        out.configurations.push((name.to_string(), q));
    }
    for params in children(root, "rotor_params") {
        for joint in children(params, "joint") {
            let Some(name) = joint.attribute("name") else {
                continue;
            };
            if !model
                .bodies
                .iter()
                .any(|b| b.joint_name == name && b.kind.nv() == 1)
            {
                continue;
            }
            let number = |key: &str| -> Option<f64> {
                joint
                    .attribute(key)
                    .and_then(|t| t.trim().parse::<f64>().ok())
                    .filter(|x| x.is_finite() && *x >= 0.0)
            };
            match (number("mass"), number("gear_ratio")) {
                (Some(inertia), Some(gear_ratio)) => out.rotors.push(Rotor {
                    joint: name.to_string(),
                    inertia,
                    gear_ratio,
                }),
                _ => out.notes.push(format!(
                    "rotor_params of joint {name:?}: mass and gear_ratio must be numbers ≥ 0; \
                     skipped"
                )),
            }
        }
    }
    Ok(out)
}

fn children<'a, 'i>(node: Node<'a, 'i>, name: &'a str) -> impl Iterator<Item = Node<'a, 'i>> {
    node.children()
        .filter(move |n| n.is_element() && n.tag_name().name() == name)
}

fn line(node: Node<'_, '_>) -> u32 {
    node.document().text_pos_at(node.range().start).row
}

/// One `<group_state>` as a configuration of `model`.
fn configuration(
    model: &Model,
    state: Node<'_, '_>,
    name: &str,
    notes: &mut Vec<String>,
) -> Vec<f64> {
    let mut q = neutral(model);
    for joint in children(state, "joint") {
        let Some(joint_name) = joint.attribute("name") else {
            continue;
        };
        let Some(body) = model.bodies.iter().find(|b| b.joint_name == joint_name) else {
            continue;
        };
        let text = joint.attribute("value").unwrap_or_default();
        let values: std::result::Result<Vec<f64>, _> =
            text.split_whitespace().map(str::parse::<f64>).collect();
        let expected = match body.kind {
            JointKind::RevoluteUnbounded { .. } => 1,
            kind => kind.nq(),
        };
        let values = match values {
            Ok(v) if v.len() == expected && v.iter().all(|x| x.is_finite()) => v,
            _ => {
                notes.push(format!(
                    "group_state {name:?}: joint {joint_name:?} value=\"{text}\" is not \
                     {expected} finite number{}; the joint is left at its neutral value",
                    if expected == 1 { "" } else { "s" }
                ));
                continue;
            }
        };
        let i = body.idx_q;
        match body.kind {
            JointKind::RevoluteUnbounded { .. } => {
                q[i] = values[0].cos();
                q[i + 1] = values[0].sin();
            }
            JointKind::FreeFlyer => {
                let norm = values[3..7].iter().map(|x| x * x).sum::<f64>().sqrt();
                q[i..i + 3].copy_from_slice(&values[..3]);
                if norm > 0.0 {
                    for k in 0..4 {
                        q[i + 3 + k] = values[3 + k] / norm;
                    }
                }
                if (norm - 1.0).abs() > 1e-9 {
                    notes.push(format!(
                        "group_state {name:?}: the quaternion of {joint_name:?} has norm \
                         {norm}; {}",
                        if norm > 0.0 {
                            "it is normalized"
                        } else {
                            "the identity is used"
                        }
                    ));
                }
            }
            _ => q[i] = values[0],
        }
    }
    q
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::urdf::{model_from_urdf_str, UrdfOptions};

    fn model() -> Model {
        let text = r#"<robot name="t"><link name="base"><inertial><mass value="1"/>
            <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
            <link name="a"/><link name="b"/>
            <joint type="revolute" name="j1"><parent link="base"/><child link="a"/>
              <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
            <joint type="continuous" name="j2"><parent link="a"/><child link="b"/>
              <axis xyz="0 1 0"/></joint></robot>"#;
        model_from_urdf_str(text, &UrdfOptions::default()).unwrap()
    }

    #[test]
    fn group_states_read_as_pinocchio_reads_them() {
        let m = model();
        let srdf = srdf_from_str(
            &m,
            r#"<robot name="t">
              <group_state name="s" group="all">
                <joint name="root_joint" value="1 2 3 0 0 2 0"/>
                <joint name="j1" value=" 5 "/><joint name="j2" value="0.3"/>
                <joint name="elsewhere" value="1"/>
              </group_state>
              <group_state name="s" group="x"><joint name="j1" value="0.2"/></group_state>
              <group_state name="u" group="x"><joint name="j1" value="0.1 0.2"/>
                <joint name="j1" value="abc"/></group_state>
              <rotor_params><joint name="j1" mass="1e-5" gear_ratio="100"/>
                <joint name="nope" mass="1" gear_ratio="1"/></rotor_params>
            </robot>"#,
        )
        .unwrap();
        assert_eq!(srdf.name, "t");
        let s = srdf.configuration("s").unwrap();
        assert_eq!(&s[..7], &[1.0, 2.0, 3.0, 0.0, 0.0, 1.0, 0.0]);
        assert_eq!(s[7], 5.0, "out of limits, kept as written");
        assert!((s[8] - 0.3f64.cos()).abs() < 1e-15 && (s[9] - 0.3f64.sin()).abs() < 1e-15);
        let u = srdf.configuration("u").unwrap();
        assert_eq!(u[7], 0.0, "wrong counts leave the joint neutral");
        assert_eq!(
            srdf.configurations.len(),
            2,
            "a repeated state keeps the first"
        );
        let notes = srdf.notes.join("\n");
        assert!(
            notes.contains("given twice") && notes.contains("norm 2"),
            "{notes}"
        );
        assert!(notes.contains("\"j1\" value=\"0.1 0.2\""), "{notes}");
        assert_eq!(srdf.rotors.len(), 1);
        assert!((srdf.rotors[0].armature() - 0.1).abs() < 1e-15);
    }

    #[test]
    fn what_is_not_an_srdf_is_refused() {
        let m = model();
        assert!(srdf_from_str(&m, "<robot").is_err());
        assert!(srdf_from_str(&m, "<urdf/>")
            .unwrap_err()
            .to_string()
            .contains("<robot>"));
        let blank = "\n  <?xml version=\"1.0\"?><robot name=\"t\"/>";
        assert!(srdf_from_str(&m, blank).unwrap().configurations.is_empty());
    }
}
