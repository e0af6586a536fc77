//! Loading a [`Model`] from URDF: a tolerant reader ([`xml`]), the inertia policy
//! ([`inertia`]), collision meshes ([`mesh`]) and the tree builder here.
//!
//! The policy follows Pinocchio and MuJoCo: compute with what the file says wherever the
//! algorithms are defined, warn (`Model::warnings`, each naming the link) about what is
//! physically questionable, refuse (an error naming the link or joint) only what no algorithm
//! can use — non-finite numbers, a negative mass, a clearly indefinite inertia, a joint type
//! without an implementation, and anything that is not one tree.
//!
//! Fixed joints are merged: the child link's inertia is added to its parent body and the child
//! stays available as a named frame. Floating, planar and spherical URDF joints are refused.
//! A `<limit>` whose four values are all zero (or absent) means no limits.

pub mod inertia;
pub mod mesh;
pub mod srdf;
pub mod xml;

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use super::geometry::{Collision, Shape};
use super::model::{Body, Frame, JointKind, Model};
use super::spatial::{Inertia, Se3, V3};
use crate::error::{Error, Result};
use xml::{GeometryDesc, JointType, Pose, UrdfDoc};

/// Largest number of links accepted (keeps a hostile file from exhausting memory).
pub const MAX_LINKS: usize = 100_000;
/// Deepest XML element nesting accepted (a URDF needs about five).
pub const MAX_XML_DEPTH: usize = 200;
/// Largest URDF file read [bytes].
pub const MAX_URDF_BYTES: u64 = 64 << 20;

/// The deepest element nesting of an XML text (a cheap scan: tags, comments and CDATA
/// are told apart roughly, which is enough to bound what the parser builds).
fn xml_depth(text: &str) -> usize {
    let bytes = text.as_bytes();
    let (mut depth, mut deepest, mut i) = (0usize, 0usize, 0usize);
    while i < bytes.len() {
        if bytes[i] == b'<' {
            let next = bytes.get(i + 1).copied();
            match next {
                Some(b'/') => depth = depth.saturating_sub(1),
                Some(b'?') | Some(b'!') => {}
                _ => {
                    // Self-closing tags do not nest.
                    let end = text[i..].find('>').map_or(bytes.len(), |e| i + e);
                    if end > 0 && bytes.get(end.wrapping_sub(1)) != Some(&b'/') {
                        depth += 1;
                        deepest = deepest.max(depth);
                    }
                    i = end;
                    continue;
                }
            }
        }
        i += 1;
    }
    deepest
}

fn bad(msg: String) -> Error {
    Error::InvalidModel(msg)
}

/// Options of the loader.
#[derive(Debug, Clone)]
pub struct UrdfOptions {
    /// Give the root link a free-flyer joint (6 DoF); otherwise it is fixed to the world.
    pub floating_base: bool,
    /// Gravity in the world frame [m/s²].
    pub gravity: V3,
    /// Refuse every physically questionable inertia (point masses, semi-definite or
    /// round-off-negative tensors, triangle-inequality violations, massless links with
    /// inertia) instead of warning.
    pub strict: bool,
    /// Folders searched for `package://` and relative mesh filenames, before those of
    /// `ROS_PACKAGE_PATH` (see [`mesh::resolve`]).
    pub package_dirs: Vec<PathBuf>,
}

impl Default for UrdfOptions {
    fn default() -> Self {
        Self {
            floating_base: true,
            gravity: V3::new(0.0, 0.0, -crate::dynamics::STANDARD_GRAVITY),
            strict: false,
            package_dirs: Vec::new(),
        }
    }
}

/// Parses a URDF document (text) into a model; relative mesh filenames are looked up in the
/// package directories only.
pub fn model_from_urdf_str(text: &str, options: &UrdfOptions) -> Result<Model> {
    load(text, None, options)
}

/// Reads and parses a URDF file (relative mesh filenames are looked up next to it first).
pub fn model_from_urdf_file(path: &Path, options: &UrdfOptions) -> Result<Model> {
    let meta = std::fs::metadata(path)
        .map_err(|e| bad(format!("cannot read URDF file {}: {e}", path.display())))?;
    if !meta.is_file() {
        return Err(bad(format!("{} is not a regular file", path.display())));
    }
    if meta.len() > MAX_URDF_BYTES {
        return Err(bad(format!(
            "{} is {} bytes; at most {MAX_URDF_BYTES} are read",
            path.display(),
            meta.len()
        )));
    }
    let bytes = std::fs::read(path)
        .map_err(|e| bad(format!("cannot read URDF file {}: {e}", path.display())))?;
    // Non-UTF-8 bytes (a Latin-1 comment) are replaced rather than refused.
    let text = String::from_utf8_lossy(&bytes);
    let dir = path
        .canonicalize()
        .ok()
        .and_then(|p| p.parent().map(Path::to_path_buf));
    load(&text, dir.as_deref(), options).map_err(|e| match e {
        Error::InvalidModel(msg) => bad(format!("{}: {msg}", path.display())),
        other => other,
    })
}

fn load(text: &str, dir: Option<&Path>, options: &UrdfOptions) -> Result<Model> {
    if text.trim().is_empty() {
        return Err(bad("the URDF is empty".into()));
    }
    let depth = xml_depth(text);
    if depth > MAX_XML_DEPTH {
        return Err(bad(format!(
            "the URDF nests elements {depth} deep (at most {MAX_XML_DEPTH} are accepted; a URDF needs about 5)"
        )));
    }
    let doc = xml::parse(text).map_err(bad)?;
    let model = build(&doc, dir, options)?;
    overflow_check(&model)?;
    Ok(model)
}

/// Refuses a model whose numbers are finite one by one but not in products (an inertial or
/// joint origin of 1e308 m): inverse dynamics at the neutral configuration, every joint moving
/// at 1 rad/s (or m/s), must be finite.
fn overflow_check(model: &Model) -> Result<()> {
    use crate::dynamics::rnea::{rnea, Gravity};
    let q = crate::dynamics::configuration::neutral(model);
    let v = vec![1.0; model.nv];
    let a = vec![0.0; model.nv];
    let mut data = crate::dynamics::Data::new(model);
    rnea(model, &mut data, &q, &v, &a, None, Gravity::Included);
    if data.out.iter().all(|x| x.is_finite()) {
        return Ok(());
    }
    Err(bad(
        "the model's numbers must be finite in products too: inverse dynamics at the neutral \
         configuration overflows (an inertial or joint origin, a mass or an inertia too large)"
            .into(),
    ))
}

fn pose(p: &Pose) -> Se3 {
    Se3::from_xyz_rpy(p.xyz, p.rpy)
}

fn finite(values: &[f64]) -> bool {
    values.iter().all(|v| v.is_finite())
}

/// A primitive collision shape, validated (sizes finite and positive). `None` for a mesh or
/// an unknown geometry.
fn primitive(link: &str, geometry: &GeometryDesc) -> Result<Option<Shape>> {
    let sizes: Vec<f64> = match geometry {
        GeometryDesc::Box { size } => size.to_vec(),
        GeometryDesc::Cylinder { radius, length } | GeometryDesc::Capsule { radius, length } => {
            vec![*radius, *length]
        }
        GeometryDesc::Sphere { radius } => vec![*radius],
        GeometryDesc::Mesh { .. } | GeometryDesc::Unknown(_) | GeometryDesc::Dropped(_) => {
            return Ok(None)
        }
    };
    if let Some(x) = sizes.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
        return Err(bad(format!(
            "link {link:?}: collision shape sizes must be finite and positive, got {x}"
        )));
    }
    Ok(Some(match *geometry {
        GeometryDesc::Box { size } => Shape::Box { size },
        GeometryDesc::Cylinder { radius, length } => Shape::Cylinder { radius, length },
        GeometryDesc::Capsule { radius, length } => Shape::Capsule { radius, length },
        GeometryDesc::Sphere { radius } => Shape::Sphere { radius },
        _ => unreachable!("meshes returned above"),
    }))
}

/// The collision meshes of the document, resolved and reduced to hulls (in parallel, each file
/// once): filename as written → hull or the reason it is not available.
fn load_meshes(
    doc: &UrdfDoc,
    dir: Option<&Path>,
    options: &UrdfOptions,
) -> HashMap<String, std::result::Result<mesh::Hull, String>> {
    let dirs = mesh::package_dirs(&options.package_dirs);
    let mut names: Vec<&str> = Vec::new();
    let mut seen = HashSet::new();
    for link in &doc.links {
        for c in &link.collisions {
            if let GeometryDesc::Mesh { filename, .. } = &c.geometry {
                if seen.insert(filename.as_str()) {
                    names.push(filename);
                }
            }
        }
    }
    let one = |name: &str| {
        let path = mesh::resolve(name, dir, &dirs)?;
        mesh::hull(&path).map_err(|e| format!("{}: {e}", path.display()))
    };
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .clamp(1, 4)
        .min(names.len().div_ceil(4).max(1));
    let results: Vec<_> = if threads <= 1 {
        names.iter().map(|n| one(n)).collect()
    } else {
        let chunk = names.len().div_ceil(threads);
        std::thread::scope(|s| {
            let handles: Vec<_> = names
                .chunks(chunk)
                .map(|part| s.spawn(move || part.iter().map(|n| one(n)).collect::<Vec<_>>()))
                .collect();
            handles
                .into_iter()
                .flat_map(|h| {
                    h.join()
                        .unwrap_or_else(|_| vec![Err("the mesh loader failed".to_string()); chunk])
                })
                .collect()
        })
    };
    names.into_iter().map(str::to_string).zip(results).collect()
}

struct Builder<'a> {
    doc: &'a UrdfDoc,
    inertias: Vec<Inertia>,
    children: HashMap<&'a str, Vec<usize>>,
    link_index: HashMap<&'a str, usize>,
    meshes: HashMap<String, std::result::Result<mesh::Hull, String>>,
    bodies: Vec<Body>,
    frames: Vec<Frame>,
    collisions: Vec<Collision>,
    warnings: Vec<String>,
    visited: usize,
}

impl Builder<'_> {
    /// Creates the body of moving joint `j` under `parent` at `placement`.
    fn moving_body(
        &mut self,
        j: usize,
        child: usize,
        parent: Option<usize>,
        placement: Se3,
    ) -> Result<usize> {
        let joint = &self.doc.joints[j];
        let axis = V3::from(joint.axis);
        let norm = axis.norm();
        if !norm.is_finite() || norm < 1e-12 {
            return Err(bad(format!(
                "joint {:?}: axis must be a non-zero finite vector",
                joint.name
            )));
        }
        let axis = axis / norm;
        let lim = joint.limit.unwrap_or_default();
        let value = |x: Option<f64>| x.unwrap_or(0.0);
        let absent = [lim.lower, lim.upper, lim.effort, lim.velocity]
            .iter()
            .all(|x| value(*x) == 0.0);
        let (lower, upper) = match joint.kind {
            JointType::Continuous => (f64::NEG_INFINITY, f64::INFINITY),
            _ if absent => (f64::NEG_INFINITY, f64::INFINITY),
            _ => (value(lim.lower), value(lim.upper)),
        };
        if lower.is_nan() || upper.is_nan() {
            return Err(bad(format!(
                "joint {:?}: limits must be numbers, got [{lower}, {upper}]",
                joint.name
            )));
        }
        let (lower, upper) = if lower > upper {
            // PyBullet's convention for a joint without limits (lower = 0, upper = -1).
            self.warnings.push(format!(
                "joint {:?}: <limit lower=\"{lower}\" upper=\"{upper}\">: lower > upper, read as \
                 no position limit (PyBullet's convention)",
                joint.name
            ));
            (f64::NEG_INFINITY, f64::INFINITY)
        } else {
            (lower, upper)
        };
        let kind = match joint.kind {
            JointType::Revolute => JointKind::Revolute { axis },
            JointType::Continuous => JointKind::RevoluteUnbounded { axis },
            JointType::Prismatic => JointKind::Prismatic { axis },
            other => {
                return Err(bad(format!(
                    "joint {:?}: type {} is not supported (revolute, continuous, prismatic \
                     and fixed are)",
                    joint.name,
                    format!("{other:?}").to_lowercase()
                )))
            }
        };
        let positive = |x: Option<f64>| match x {
            Some(x) if !absent && x > 0.0 => x,
            _ => f64::INFINITY,
        };
        self.bodies.push(Body {
            joint_name: joint.name.clone(),
            link_name: joint.child.clone(),
            parent,
            placement,
            kind,
            inertia: self.inertias[child],
            idx_q: 0,
            idx_v: 0,
            lower,
            upper,
            effort: positive(lim.effort),
            velocity: positive(lim.velocity),
            armature: 0.0,
            canonical: None,
            inertia_origin: Default::default(),
            inertia_blocks: Default::default(),
        });
        Ok(self.bodies.len() - 1)
    }

    /// The collision shapes of link `link`, attached to `body` at `offset`.
    fn collisions_of(&mut self, link: usize, body: Option<usize>, offset: Se3) -> Result<()> {
        let l = &self.doc.links[link];
        for c in &l.collisions {
            if !finite(&c.origin.xyz) || !finite(&c.origin.rpy) {
                return Err(bad(format!(
                    "link {:?}: collision origin must be finite",
                    l.name
                )));
            }
            let shape = match &c.geometry {
                GeometryDesc::Mesh { filename, scale } => {
                    if let Some(s) = scale.iter().find(|s| !s.is_finite() || **s == 0.0) {
                        return Err(bad(format!(
                            "link {:?}: <mesh filename={filename:?}> scale must be finite and \
                             non-zero, got {s}",
                            l.name
                        )));
                    }
                    match &self.meshes[filename] {
                        Ok(hull) => Shape::ConvexHull {
                            vertices: if *scale == [1.0; 3] {
                                hull.clone()
                            } else {
                                hull.iter()
                                    .map(|v| [v[0] * scale[0], v[1] * scale[1], v[2] * scale[2]])
                                    .collect()
                            },
                        },
                        Err(reason) => {
                            self.warnings.push(format!(
                                "link {:?}: collision mesh {filename:?} not loaded ({reason}); \
                                 the simulator will not see it",
                                l.name
                            ));
                            continue;
                        }
                    }
                }
                GeometryDesc::Dropped(why) => {
                    self.warnings.push(format!("link {:?}: {why}", l.name));
                    continue;
                }
                GeometryDesc::Unknown(kind) => {
                    self.warnings.push(format!(
                        "link {:?}: collision geometry <{kind}> is not a URDF shape; ignored",
                        l.name
                    ));
                    continue;
                }
                primitive_shape => match primitive(&l.name, primitive_shape)? {
                    Some(s) => s,
                    None => continue,
                },
            };
            self.collisions.push(Collision {
                link: l.name.clone(),
                body,
                placement: offset.compose(&pose(&c.origin)),
                shape,
            });
        }
        Ok(())
    }

    /// Depth-first walk from the root link (children in file order, parents first), iterative
    /// so that deep chains cannot overflow the stack.
    fn visit(&mut self, root: usize, root_body: Option<usize>) -> Result<()> {
        // (link, body of the parent side, placement in that body, joint reaching the link)
        let mut stack: Vec<(usize, Option<usize>, Se3, Option<usize>)> =
            vec![(root, root_body, Se3::identity(), None)];
        while let Some((link, parent_body, placement, via)) = stack.pop() {
            self.visited += 1;
            let moving = via.filter(|&j| self.doc.joints[j].kind != JointType::Fixed);
            let (body, offset) = match moving {
                Some(j) => (
                    Some(self.moving_body(j, link, parent_body, placement)?),
                    Se3::identity(),
                ),
                None => {
                    if via.is_some() {
                        if let Some(b) = parent_body {
                            let moved = placement.act_inertia(&self.inertias[link]);
                            self.bodies[b].inertia = self.bodies[b].inertia.add(&moved);
                        }
                    }
                    (parent_body, placement)
                }
            };
            let doc = self.doc;
            let l = &doc.links[link];
            self.frames.push(Frame {
                name: l.name.clone(),
                body,
                placement: offset,
            });
            self.collisions_of(link, body, offset)?;
            if let Some(children) = self.children.get(l.name.as_str()) {
                for &j in children.iter().rev() {
                    let joint = &doc.joints[j];
                    let child = self.link_index[joint.child.as_str()];
                    stack.push((child, body, offset.compose(&pose(&joint.origin)), Some(j)));
                }
            }
        }
        Ok(())
    }
}

/// Builds the model from a parsed document.
fn build(doc: &UrdfDoc, dir: Option<&Path>, options: &UrdfOptions) -> Result<Model> {
    if doc.links.is_empty() {
        return Err(bad("the URDF has no <link>".into()));
    }
    if doc.links.len() > MAX_LINKS {
        return Err(bad(format!(
            "the URDF has {} links; at most {MAX_LINKS} are accepted",
            doc.links.len()
        )));
    }
    if !finite(&[options.gravity.x, options.gravity.y, options.gravity.z]) {
        return Err(crate::invalid!("gravity must be finite"));
    }
    let mut link_index = HashMap::new();
    for (i, l) in doc.links.iter().enumerate() {
        if link_index.insert(l.name.as_str(), i).is_some() {
            return Err(bad(format!("link {:?} is defined twice", l.name)));
        }
    }
    let mut warnings = doc.notes.clone();
    let mut inertias = Vec::with_capacity(doc.links.len());
    let mut indefinite = Vec::new();
    for (i, l) in doc.links.iter().enumerate() {
        let checked = inertia::check(l.inertial.as_ref(), options.strict)
            .map_err(|reason| bad(format!("link {:?}: {reason}", l.name)))?;
        warnings.extend(
            checked
                .warnings
                .iter()
                .map(|w| format!("link {:?}: {w}", l.name)),
        );
        if let Some(moments) = checked.indefinite {
            indefinite.push((i, moments));
        }
        inertias.push(checked.inertia);
    }
    let mut children: HashMap<&str, Vec<usize>> = HashMap::new();
    let mut parent_of: HashMap<&str, &str> = HashMap::new();
    let mut joint_names = HashMap::new();
    for (j, joint) in doc.joints.iter().enumerate() {
        if joint_names.insert(joint.name.as_str(), j).is_some() {
            return Err(bad(format!("joint {:?} is defined twice", joint.name)));
        }
        for (role, link) in [("parent", &joint.parent), ("child", &joint.child)] {
            if !link_index.contains_key(link.as_str()) {
                return Err(bad(format!(
                    "joint {:?}: {role} link {link:?} does not exist",
                    joint.name
                )));
            }
        }
        if !finite(&joint.origin.xyz) || !finite(&joint.origin.rpy) {
            return Err(bad(format!(
                "joint {:?}: origin must be finite",
                joint.name
            )));
        }
        if let Some(previous) = parent_of.insert(joint.child.as_str(), joint.name.as_str()) {
            return Err(bad(format!(
                "link {:?} has two parent joints ({previous:?} and {:?}): kinematic loops are not supported",
                joint.child, joint.name
            )));
        }
        children.entry(joint.parent.as_str()).or_default().push(j);
    }
    let roots: Vec<&str> = doc
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|n| !parent_of.contains_key(n))
        .collect();
    let root = match roots.as_slice() {
        [root] => *root,
        [] => {
            return Err(bad(
                "the URDF has no root link: its joints form a cycle".into()
            ))
        }
        many => {
            return Err(bad(format!(
                "the URDF has several root links: {many:?}; it must be one tree"
            )))
        }
    };
    let meshes = load_meshes(doc, dir, options);
    let mut builder = Builder {
        doc,
        inertias,
        children,
        link_index,
        meshes,
        bodies: Vec::new(),
        frames: Vec::new(),
        collisions: Vec::new(),
        warnings,
        visited: 0,
    };
    let root_index = builder.link_index[root];
    let root_body = if options.floating_base {
        builder.bodies.push(Body {
            joint_name: "root_joint".into(),
            link_name: root.to_string(),
            parent: None,
            placement: Se3::identity(),
            kind: JointKind::FreeFlyer,
            inertia: builder.inertias[root_index],
            idx_q: 0,
            idx_v: 0,
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
            effort: f64::INFINITY,
            velocity: f64::INFINITY,
            armature: 0.0,
            canonical: None,
            inertia_origin: Default::default(),
            inertia_blocks: Default::default(),
        });
        Some(0)
    } else {
        None
    };
    builder.visit(root_index, root_body)?;
    if builder.visited != doc.links.len() {
        let seen: HashSet<&str> = builder.frames.iter().map(|f| f.name.as_str()).collect();
        let lost: Vec<&str> = doc
            .links
            .iter()
            .map(|l| l.name.as_str())
            .filter(|n| !seen.contains(n))
            .take(5)
            .collect();
        return Err(bad(format!(
            "links {lost:?} are not connected to the root {root:?} (a cycle?)"
        )));
    }
    check_indefinite(&mut builder, &indefinite)?;
    let mut model = Model::new(
        doc.name.clone(),
        builder.bodies,
        builder.frames,
        options.gravity,
    );
    model.collisions = builder.collisions;
    model.warnings = builder.warnings;
    Ok(model)
}

/// A link whose own inertia is clearly indefinite is kept only when it is merged (by fixed
/// joints) into a body whose total inertia is not, or welded to the world.
fn check_indefinite(builder: &mut Builder<'_>, links: &[(usize, [f64; 3])]) -> Result<()> {
    for &(link, l) in links {
        let name = &builder.doc.links[link].name;
        let moments = format!("{:.3e}, {:.3e}, {:.3e}", l[0], l[1], l[2]);
        let body = builder
            .frames
            .iter()
            .find(|f| f.name == *name)
            .and_then(|f| f.body);
        let Some(b) = body else {
            builder.warnings.push(format!(
                "link {name:?}: rotational inertia is indefinite (principal moments {moments}); \
                 it is welded to the world (fixed base) and not used"
            ));
            continue;
        };
        let owner = &builder.bodies[b];
        if let Some(total) = inertia::clearly_indefinite(&owner.inertia) {
            let whole = if owner.link_name == *name {
                String::new()
            } else {
                format!(
                    ", and so is the body {:?} it is merged into ({:.3e}, {:.3e}, {:.3e})",
                    owner.link_name, total[0], total[1], total[2]
                )
            };
            return Err(bad(format!(
                "link {name:?}: rotational inertia is indefinite (principal moments {moments}, \
                 beyond the round-off tolerance){whole}: no mass distribution has it and \
                 forward dynamics with it is meaningless"
            )));
        }
        builder.warnings.push(format!(
            "link {name:?}: rotational inertia is indefinite on its own (principal moments \
             {moments}); it is kept because the body {:?} it is merged into by fixed joints is \
             not",
            owner.link_name
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests;
