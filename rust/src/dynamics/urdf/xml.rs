//! Reading a URDF document (parsed by `roxmltree`) into the plain description the builder
//! uses: links (inertial, collision geometry) and joints (type, frames, axis, limits).
//!
//! Tolerance, as urdfdom (what Pinocchio and ROS read) or more:
//! * Only what dynamics and collision use is read. `<visual>`, `<material>`, `<texture>`,
//!   `<gazebo>`, `<transmission>`, `<ros2_control>` and any other extension element are never
//!   looked at, so nothing in them can make a file unreadable.
//! * Where urdfdom takes the first of repeated elements (`<inertial>`, `<origin>`, `<axis>`,
//!   `<limit>`), so does this reader, and it notes the repetition.
//! * An undeclared namespace prefix (a xacro leftover such as `<xacro:property>`) is declared
//!   on the fly instead of failing the parse.
//!
//! Malformed dynamics elements are errors naming the link or joint and the element: a missing
//! or non-numeric attribute, a vector of the wrong length, an unknown joint type.

use std::str::FromStr;

use roxmltree::{Document, Node, ParsingOptions};

/// Largest number of XML nodes parsed (elements, attributes' text, comments).
const MAX_NODES: u32 = 20_000_000;
/// Undeclared namespace prefixes declared on the fly, at most.
const MAX_UNDECLARED_PREFIXES: usize = 16;

/// A frame offset: translation [m] and roll-pitch-yaw [rad].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose {
    pub xyz: [f64; 3],
    pub rpy: [f64; 3],
}

/// `<inertial>`: the values as written.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InertialDesc {
    /// COM frame in the link frame.
    pub origin: Pose,
    /// Mass [kg].
    pub mass: f64,
    /// ixx, ixy, ixz, iyy, iyz, izz about the COM, COM-frame axes [kg·m²].
    pub inertia: [f64; 6],
}

/// A collision geometry as written.
#[derive(Debug, Clone, PartialEq)]
pub enum GeometryDesc {
    Box {
        size: [f64; 3],
    },
    Cylinder {
        radius: f64,
        length: f64,
    },
    Capsule {
        radius: f64,
        length: f64,
    },
    Sphere {
        radius: f64,
    },
    Mesh {
        filename: String,
        scale: [f64; 3],
    },
    /// A geometry element this reader does not know (kept for a warning).
    Unknown(String),
    /// A geometry read past, with why (kept for a warning).
    Dropped(String),
}

/// `<collision>`.
#[derive(Debug, Clone, PartialEq)]
pub struct CollisionDesc {
    pub origin: Pose,
    pub geometry: GeometryDesc,
}

/// `<link>`.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkDesc {
    pub name: String,
    pub inertial: Option<InertialDesc>,
    pub collisions: Vec<CollisionDesc>,
}

/// `<limit>`: every attribute optional (absent ones are `None`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LimitDesc {
    pub lower: Option<f64>,
    pub upper: Option<f64>,
    pub effort: Option<f64>,
    pub velocity: Option<f64>,
}

/// The joint types of URDF.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointType {
    Revolute,
    Continuous,
    Prismatic,
    Fixed,
    Floating,
    Planar,
    Spherical,
}

/// `<joint>`.
#[derive(Debug, Clone, PartialEq)]
pub struct JointDesc {
    pub name: String,
    pub kind: JointType,
    pub parent: String,
    pub child: String,
    pub origin: Pose,
    /// Joint axis in the joint frame (default x, as urdfdom).
    pub axis: [f64; 3],
    pub limit: Option<LimitDesc>,
}

/// A parsed URDF: the robot's name, its links and joints in file order, and notes on what was
/// tolerated (repeated elements, declared prefixes), each naming where.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct UrdfDoc {
    pub name: String,
    pub links: Vec<LinkDesc>,
    pub joints: Vec<JointDesc>,
    pub notes: Vec<String>,
}

type Res<T> = std::result::Result<T, String>;

/// Parses URDF text. Errors are messages naming the element.
pub fn parse(text: &str) -> Res<UrdfDoc> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let options = ParsingOptions {
        allow_dtd: true,
        nodes_limit: MAX_NODES,
    };
    let mut patched: Option<String> = None;
    let mut declared = Vec::new();
    let mut repaired: Option<Vec<String>> = None;
    loop {
        let source = patched.as_deref().unwrap_or(text);
        match Document::parse_with_options(source, options) {
            Ok(doc) => {
                let mut out = read_robot(&doc)?;
                out.notes.extend(repaired.unwrap_or_default());
                for prefix in declared {
                    out.notes.push(format!(
                        "the namespace prefix {prefix:?} is used but never declared (a xacro \
                         leftover?); its elements are ignored"
                    ));
                }
                return Ok(out);
            }
            Err(roxmltree::Error::UnknownNamespace(prefix, _))
                if declared.len() < MAX_UNDECLARED_PREFIXES && !declared.contains(&prefix) =>
            {
                let Some(at) = root_tag_end(source) else {
                    return Err(format!(
                        "not a valid URDF document: unknown namespace prefix {prefix:?}"
                    ));
                };
                let mut s = String::with_capacity(source.len() + 64);
                s.push_str(&source[..at]);
                s.push_str(&format!(" xmlns:{prefix}=\"urn:gzmp:undeclared:{prefix}\""));
                s.push_str(&source[at..]);
                declared.push(prefix);
                patched = Some(s);
            }
            Err(roxmltree::Error::NodesLimitReached) => {
                return Err(format!(
                    "the URDF has more than {MAX_NODES} XML nodes; it is refused by size"
                ))
            }
            Err(e) => {
                if repaired.is_none() {
                    if let Some((fixed, notes)) = repair(source) {
                        patched = Some(fixed);
                        repaired = Some(notes);
                        continue;
                    }
                }
                return Err(format!("not a valid URDF document: {e}"));
            }
        }
    }
}

/// What XML refuses but a URDF reader can safely read past (TinyXML, under urdfdom, does): a
/// malformed `<?xml …?>` declaration at the start (the text is already decoded) and control
/// characters, which are read as spaces. `None` when there is neither.
fn repair(text: &str) -> Option<(String, Vec<String>)> {
    let mut notes = Vec::new();
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    let lead = text.len() - text.trim_start().len();
    if text[lead..].starts_with("<?") {
        if let Some(end) = text[lead..].find("?>") {
            let declaration = &text[lead..lead + end + 2];
            if Document::parse(&format!("{declaration}<r/>")).is_err() {
                out.push_str(&text[..lead]);
                out.extend(declaration.chars().map(|c| if c == '\n' { c } else { ' ' }));
                rest = &text[lead + end + 2..];
                notes.push("the XML declaration is malformed; it is ignored".to_string());
            } else if lead > 0 && declaration.starts_with("<?xml") {
                // XML wants the declaration first; TinyXML (urdfdom) reads past blank lines.
                rest = &text[lead..];
                notes.push(format!(
                    "the XML declaration <?xml …?> comes after {lead} blank character{} (XML \
                     wants it first); they are ignored",
                    if lead == 1 { "" } else { "s" }
                ));
            }
        }
    }
    let mut controls = 0usize;
    for c in rest.chars() {
        let allowed = !c.is_control() || matches!(c, '\t' | '\n' | '\r') || (c as u32) > 0x9f;
        if allowed && c != '\u{fffe}' && c != '\u{ffff}' {
            out.push(c);
        } else {
            controls += 1;
            out.push(' ');
        }
    }
    if controls > 0 {
        notes.push(format!(
            "{controls} control character{} (not allowed in XML) read as spaces",
            if controls == 1 { "" } else { "s" }
        ));
    }
    (!notes.is_empty()).then_some((out, notes))
}

/// Byte offset just after the name of the `<robot` start tag (where attributes may go).
fn root_tag_end(text: &str) -> Option<usize> {
    let mut from = 0;
    while let Some(i) = text[from..].find("<robot") {
        let at = from + i + "<robot".len();
        match text.as_bytes().get(at) {
            Some(c) if c.is_ascii_whitespace() || *c == b'>' || *c == b'/' => return Some(at),
            _ => from = at,
        }
    }
    None
}

fn read_robot(doc: &Document<'_>) -> Res<UrdfDoc> {
    let root = doc.root_element();
    if root.tag_name().name() != "robot" {
        return Err(format!(
            "not a URDF document: the root element is <{}>, not <robot>",
            root.tag_name().name()
        ));
    }
    let mut out = UrdfDoc {
        name: root.attribute("name").unwrap_or_default().to_string(),
        ..Default::default()
    };
    // Only direct children: <transmission> and <gazebo> hold <joint>/<link> elements of their own.
    for node in root.children().filter(|n| n.is_element()) {
        match node.tag_name().name() {
            "link" => out.links.push(read_link(node, &mut out.notes)?),
            "joint" => out.joints.push(read_joint(node, &mut out.notes)?),
            _ => {}
        }
    }
    Ok(out)
}

/// Children elements named `name`.
fn children<'a, 'i>(node: Node<'a, 'i>, name: &'a str) -> impl Iterator<Item = Node<'a, 'i>> {
    node.children()
        .filter(move |n| n.is_element() && n.tag_name().name() == name)
}

/// The first child named `name`, noting repetitions (urdfdom takes the first too).
fn first<'a, 'i>(
    node: Node<'a, 'i>,
    name: &'a str,
    owner: &str,
    notes: &mut Vec<String>,
) -> Option<Node<'a, 'i>> {
    let mut all = children(node, name);
    let head = all.next();
    let more = all.count();
    if more > 0 {
        notes.push(format!(
            "{owner}: {} <{name}> elements; the first is used",
            more + 1
        ));
    }
    head
}

fn number<T: FromStr>(text: &str, owner: &str, element: &str, attribute: &str) -> Res<T> {
    text.trim()
        .parse::<T>()
        .map_err(|_| format!("{owner}: <{element} {attribute}=\"{text}\">: not a number"))
}

/// A required numeric attribute.
fn required(node: Node<'_, '_>, attribute: &str, owner: &str) -> Res<f64> {
    let element = node.tag_name().name();
    match node.attribute(attribute) {
        Some(text) => number(text, owner, element, attribute),
        None => Err(format!(
            "{owner}: <{element}> has no {attribute:?} attribute"
        )),
    }
}

/// An optional numeric attribute.
fn optional(node: Node<'_, '_>, attribute: &str, owner: &str) -> Res<Option<f64>> {
    let element = node.tag_name().name();
    node.attribute(attribute)
        .map(|text| number(text, owner, element, attribute))
        .transpose()
}

/// A vector attribute of exactly `N` numbers (`default` when absent).
fn vector<const N: usize>(
    node: Node<'_, '_>,
    attribute: &str,
    owner: &str,
    default: [f64; N],
) -> Res<[f64; N]> {
    let element = node.tag_name().name();
    let Some(text) = node.attribute(attribute) else {
        return Ok(default);
    };
    let parts: Vec<&str> = text.split_whitespace().collect();
    if parts.len() != N {
        return Err(format!(
            "{owner}: <{element} {attribute}=\"{text}\">: expected {N} numbers, got {}",
            parts.len()
        ));
    }
    let mut out = [0.0; N];
    for (o, p) in out.iter_mut().zip(&parts) {
        *o = number(p, owner, element, attribute)?;
    }
    Ok(out)
}

fn pose(node: Option<Node<'_, '_>>, owner: &str) -> Res<Pose> {
    let Some(node) = node else {
        return Ok(Pose::default());
    };
    Ok(Pose {
        xyz: vector(node, "xyz", owner, [0.0; 3])?,
        rpy: vector(node, "rpy", owner, [0.0; 3])?,
    })
}

fn name_of(node: Node<'_, '_>, what: &str) -> Res<String> {
    match node.attribute("name") {
        Some(n) if !n.is_empty() => Ok(n.to_string()),
        _ => {
            let pos = node.document().text_pos_at(node.range().start);
            Err(format!("a <{what}> at line {} has no name", pos.row))
        }
    }
}

fn read_link(node: Node<'_, '_>, notes: &mut Vec<String>) -> Res<LinkDesc> {
    let name = name_of(node, "link")?;
    let owner = format!("link {name:?}");
    let inertial = match first(node, "inertial", &owner, notes) {
        None => None,
        Some(i) => {
            let origin = pose(first(i, "origin", &owner, notes), &owner)?;
            let mass = first(i, "mass", &owner, notes)
                .ok_or_else(|| format!("{owner}: <inertial> has no <mass>"))?;
            let mass = required(mass, "value", &owner)?;
            let tensor = first(i, "inertia", &owner, notes)
                .ok_or_else(|| format!("{owner}: <inertial> has no <inertia>"))?;
            let mut inertia = [0.0; 6];
            for (k, a) in ["ixx", "ixy", "ixz", "iyy", "iyz", "izz"]
                .iter()
                .enumerate()
            {
                inertia[k] = required(tensor, a, &owner)?;
            }
            Some(InertialDesc {
                origin,
                mass,
                inertia,
            })
        }
    };
    let mut collisions = Vec::new();
    for c in children(node, "collision") {
        let origin = pose(first(c, "origin", &owner, notes), &owner)?;
        let geometry = first(c, "geometry", &owner, notes)
            .ok_or_else(|| format!("{owner}: <collision> has no <geometry>"))?;
        collisions.push(CollisionDesc {
            origin,
            geometry: read_geometry(geometry, &owner)?,
        });
    }
    Ok(LinkDesc {
        name,
        inertial,
        collisions,
    })
}

fn read_geometry(node: Node<'_, '_>, owner: &str) -> Res<GeometryDesc> {
    let Some(shape) = node.children().find(|n| n.is_element()) else {
        return Err(format!("{owner}: <collision><geometry> is empty"));
    };
    Ok(match shape.tag_name().name() {
        "box" => match shape.attribute("size") {
            Some(_) => GeometryDesc::Box {
                size: vector(shape, "size", owner, [0.0; 3])?,
            },
            None => return Err(format!("{owner}: <box> has no \"size\" attribute")),
        },
        "cylinder" => GeometryDesc::Cylinder {
            radius: required(shape, "radius", owner)?,
            length: required(shape, "length", owner)?,
        },
        "capsule" => GeometryDesc::Capsule {
            radius: required(shape, "radius", owner)?,
            length: required(shape, "length", owner)?,
        },
        "sphere" => GeometryDesc::Sphere {
            radius: required(shape, "radius", owner)?,
        },
        "mesh" => {
            let filename = match shape.attribute("filename") {
                Some(f) if !f.trim().is_empty() => f.trim().to_string(),
                _ => return Err(format!("{owner}: <mesh> has no \"filename\" attribute")),
            };
            // urdfdom wants three numbers; a single one (uniform scale) is read too. Another
            // count makes urdfdom drop the collision element (Pinocchio loads without it): so
            // does this reader, with a note.
            let scale = match shape
                .attribute("scale")
                .map(|s| s.split_whitespace().count())
            {
                Some(1) => [required(shape, "scale", owner)?; 3],
                Some(0 | 3) | None => vector(shape, "scale", owner, [1.0; 3])?,
                Some(n) => {
                    return Ok(GeometryDesc::Dropped(format!(
                        "<mesh filename={filename:?} scale=\"{}\">: {n} numbers, 3 expected; \
                         the collision mesh is dropped (as urdfdom drops it)",
                        shape.attribute("scale").unwrap_or_default()
                    )))
                }
            };
            GeometryDesc::Mesh { filename, scale }
        }
        other => GeometryDesc::Unknown(other.to_string()),
    })
}

fn read_joint(node: Node<'_, '_>, notes: &mut Vec<String>) -> Res<JointDesc> {
    let name = name_of(node, "joint")?;
    let owner = format!("joint {name:?}");
    let kind = match node.attribute("type") {
        Some("revolute") => JointType::Revolute,
        Some("continuous") => JointType::Continuous,
        Some("prismatic") => JointType::Prismatic,
        Some("fixed") => JointType::Fixed,
        Some("floating") => JointType::Floating,
        Some("planar") => JointType::Planar,
        Some("spherical") => JointType::Spherical,
        Some(other) => {
            return Err(format!(
                "{owner}: unknown joint type {other:?} (URDF has revolute, continuous, \
                 prismatic, fixed, floating and planar)"
            ))
        }
        None => return Err(format!("{owner}: no \"type\" attribute")),
    };
    let link = |role: &str, notes: &mut Vec<String>| -> Res<String> {
        let element = first(node, role, &owner, notes)
            .ok_or_else(|| format!("{owner}: no <{role}> element"))?;
        match element.attribute("link") {
            Some(l) if !l.is_empty() => Ok(l.to_string()),
            _ => Err(format!("{owner}: <{role}> has no \"link\" attribute")),
        }
    };
    let parent = link("parent", notes)?;
    let child = link("child", notes)?;
    let origin = pose(first(node, "origin", &owner, notes), &owner)?;
    let axis = match first(node, "axis", &owner, notes) {
        Some(a) => vector(a, "xyz", &owner, [1.0, 0.0, 0.0])?,
        None => [1.0, 0.0, 0.0],
    };
    let limit = match first(node, "limit", &owner, notes) {
        Some(l) => Some(LimitDesc {
            lower: optional(l, "lower", &owner)?,
            upper: optional(l, "upper", &owner)?,
            effort: optional(l, "effort", &owner)?,
            velocity: optional(l, "velocity", &owner)?,
        }),
        None => None,
    };
    Ok(JointDesc {
        name,
        kind,
        parent,
        child,
        origin,
        axis,
        limit,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_dynamics_and_ignores_extensions() {
        let doc = parse(
            r#"<?xml version="1.0"?>
            <robot name="r" xmlns:xacro="http://ros.org/wiki/xacro">
              <material name="m"><color rgba="1 0 0 1 0.5"/><texture/><xacro:if value="x"/></material>
              <link name="a">
                <visual><geometry><mesh/></geometry><material name="q"><texture/></material></visual>
                <inertial><mass value="2"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
                <collision><origin xyz="0 0 1"/><geometry><mesh filename="package://p/m.stl" scale="2"/></geometry></collision>
              </link>
              <link name="b"/>
              <joint name="j" type="revolute"><parent link="a"/><child link="b"/>
                <axis xyz="0 1 0"/><axis xyz="1 0 0"/><limit effort="3" velocity="1"/></joint>
              <transmission name="t"><joint name="j"><hardwareInterface>x</hardwareInterface></joint></transmission>
              <gazebo reference="a"><sensor:camera/><mu1>0.2</mu1></gazebo>
            </robot>"#,
        )
        .unwrap();
        assert_eq!(doc.links.len(), 2);
        assert_eq!(doc.joints.len(), 1);
        assert_eq!(doc.joints[0].axis, [0.0, 1.0, 0.0]);
        assert_eq!(doc.joints[0].limit.unwrap().lower, None);
        assert_eq!(doc.links[0].inertial.unwrap().mass, 2.0);
        assert_eq!(
            doc.links[0].collisions[0].geometry,
            GeometryDesc::Mesh {
                filename: "package://p/m.stl".into(),
                scale: [2.0; 3]
            }
        );
        assert!(
            doc.notes.iter().any(|n| n.contains("2 <axis>")),
            "{:?}",
            doc.notes
        );
        assert!(
            doc.notes.iter().any(|n| n.contains("\"sensor\"")),
            "{:?}",
            doc.notes
        );
    }

    #[test]
    fn malformed_dynamics_elements_name_the_element() {
        for (bad, fragment) in [
            (
                r#"<link name="l"><inertial><mass value="x"/></inertial></link>"#,
                r#"link "l": <mass value="x">: not a number"#,
            ),
            (
                r#"<link name="l"><inertial><origin xyz="1 2"/><mass value="1"/></inertial></link>"#,
                "expected 3 numbers, got 2",
            ),
            (
                r#"<link name="l"><inertial><mass value="1"/><inertia ixx="1"/></inertial></link>"#,
                r#"<inertia> has no "ixy""#,
            ),
            (
                r#"<joint name="j" type="hinge"><parent link="a"/><child link="b"/></joint>"#,
                r#"joint "j": unknown joint type "hinge""#,
            ),
            (
                r#"<joint name="j" type="revolute"><child link="b"/></joint>"#,
                "no <parent>",
            ),
            (
                r#"<joint name="j" type="revolute"><parent link="a"/><child link="b"/><limit lower="a"/></joint>"#,
                r#"<limit lower="a">"#,
            ),
            (
                r#"<link name="l"><collision><geometry><box/></geometry></collision></link>"#,
                r#"<box> has no "size""#,
            ),
            (r#"<link/>"#, "has no name"),
        ] {
            let err = parse(&format!("<robot name=\"r\">{bad}</robot>")).unwrap_err();
            assert!(err.contains(fragment), "{err} does not contain {fragment}");
        }
        assert!(parse("<robt/>").unwrap_err().contains("not <robot>"));
        // what TinyXML reads past: a broken declaration, control characters in a comment
        let doc = parse(
            "<?xml link=\"1.0\"?>\n<!-- a\u{12}b --><robot name=\"r\">\0<link name=\"a\"/></robot>",
        )
        .unwrap();
        assert_eq!(doc.links.len(), 1);
        assert!(
            doc.notes.iter().any(|n| n.contains("declaration")),
            "{:?}",
            doc.notes
        );
        assert!(
            doc.notes.iter().any(|n| n.contains("2 control characters")),
            "{:?}",
            doc.notes
        );
        assert!(parse("<robot").unwrap_err().contains("not a valid URDF"));
    }
}
