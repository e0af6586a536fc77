//! The loader on whole documents: tolerance, the inertia policy at the body level, meshes.

use super::*;
use crate::dynamics::geometry::Shape;

const BASE: &str = r#"<link name="base"><inertial><mass value="5"/>
    <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>"#;

fn robot(parts: &str) -> String {
    format!(r#"<?xml version="1.0"?><robot name="r">{BASE}{parts}</robot>"#)
}

fn link(name: &str, mass: &str, inertia: &str) -> String {
    format!(
        r#"<link name="{name}"><inertial><mass value="{mass}"/><inertia {inertia}/></inertial></link>"#
    )
}

fn joint(name: &str, kind: &str, child: &str) -> String {
    format!(
        r#"<joint name="{name}" type="{kind}"><parent link="base"/><child link="{child}"/>
        <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#
    )
}

fn load(text: &str) -> Result<Model> {
    model_from_urdf_str(text, &UrdfOptions::default())
}

#[test]
fn what_dynamics_does_not_read_never_makes_a_file_unreadable() {
    // iCub's <texture/> without filename, a 4-element vector in a visual, xacro left in a
    // material, Gazebo and transmission blocks, a duplicate <axis>.
    let text = robot(
        r#"<material name="m"><texture/><xacro:property name="x" value="1"/></material>
        <link name="a"><visual><origin xyz="0 0 0 1"/><geometry><mesh filename=""/></geometry>
          <material name="n"><color rgba="1 1 1"/><texture/></material></visual>
          <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
        <joint name="j" type="revolute"><parent link="base"/><child link="a"/>
          <axis xyz="0 1 0"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/>
          <dynamics damping="0.1"/><mimic joint="x"/><safety_controller k_velocity="1"/></joint>
        <gazebo reference="a"><material>Gazebo/Grey</material><sensor type="camera"><camera><image/></camera></sensor></gazebo>
        <transmission name="t"><type>x</type><joint name="j"><hardwareInterface>E</hardwareInterface></joint>
          <actuator name="m"><mechanicalReduction>1</mechanicalReduction></actuator></transmission>"#,
    );
    let m = load(&text).unwrap();
    assert_eq!(m.joint_names(), ["j"]);
    match m.bodies[1].kind {
        JointKind::Revolute { axis } => assert_eq!(axis, V3::new(0.0, 1.0, 0.0)),
        other => panic!("{other:?}"),
    }
    assert!(
        m.warnings
            .iter()
            .any(|w| w.contains("\"j\"") && w.contains("2 <axis>")),
        "{:?}",
        m.warnings
    );
    assert!(m.warnings.iter().any(|w| w.contains("\"xacro\"")));
}

#[test]
fn questionable_inertias_load_with_warnings_naming_the_link() {
    let text = robot(
        &[
            link(
                "optical_frame",
                "0.01",
                r#"ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0""#,
            ),
            joint("fix_optical", "fixed", "optical_frame"),
            link(
                "foot",
                "0",
                r#"ixx="5e-7" ixy="0" ixz="0" iyy="8e-7" iyz="0" izz="5e-7""#,
            ),
            joint("fix_foot", "fixed", "foot"),
            link(
                "hand",
                "0.3",
                r#"ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.03""#,
            ),
            joint("wrist", "revolute", "hand"),
            link(
                "trunk",
                "1",
                r#"ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="-2.2e-22""#,
            ),
            joint("waist", "revolute", "trunk"),
        ]
        .concat(),
    );
    let m = load(&text).unwrap();
    for (name, what) in [
        ("optical_frame", "point mass"),
        ("foot", "massless"),
        ("hand", "triangle"),
        ("trunk", "round-off"),
    ] {
        assert!(
            m.warnings
                .iter()
                .any(|w| w.starts_with(&format!("link {name:?}")) && w.contains(what)),
            "{name}: {what} not in {:?}",
            m.warnings
        );
    }
    assert!((m.mass() - 6.31).abs() < 1e-12);
    let strict = UrdfOptions {
        strict: true,
        ..Default::default()
    };
    let err = model_from_urdf_str(&text, &strict).unwrap_err().to_string();
    assert!(err.contains("optical_frame"), "{err}");
}

#[test]
fn an_indefinite_inertia_is_kept_only_inside_a_valid_body() {
    let indefinite = r#"ixx="2e-8" ixy="6e-8" ixz="1e-8" iyy="3e-8" iyz="8e-9" izz="4e-8""#;
    // Tiago's antennas: indefinite on their own, merged into a heavy base by fixed joints.
    let merged = robot(
        &[
            link("antenna", "1e-6", indefinite),
            joint("fix_antenna", "fixed", "antenna"),
        ]
        .concat(),
    );
    let m = load(&merged).unwrap();
    assert!(
        m.warnings
            .iter()
            .any(|w| w.contains("\"antenna\"") && w.contains("kept because the body \"base\"")),
        "{:?}",
        m.warnings
    );
    // Alone on a moving joint it is refused, naming the link.
    let alone = robot(
        &[
            link("antenna", "1e-6", indefinite),
            joint("j", "revolute", "antenna"),
        ]
        .concat(),
    );
    let err = load(&alone).unwrap_err().to_string();
    assert!(
        err.contains("\"antenna\"") && err.contains("indefinite"),
        "{err}"
    );
}

#[test]
fn collision_meshes_become_hulls_and_missing_ones_are_warnings() {
    let dir = std::env::temp_dir().join(format!("gzmp-urdf-test-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("meshes")).unwrap();
    let mut stl = String::from("solid box\n");
    let c = |i: usize| [(i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32];
    for (a, b, d) in [
        (0, 1, 2),
        (1, 3, 2),
        (4, 5, 6),
        (5, 7, 6),
        (0, 1, 4),
        (2, 3, 6),
    ] {
        stl += "facet normal 0 0 0\nouter loop\n";
        for v in [c(a), c(b), c(d)] {
            stl += &format!("vertex {} {} {}\n", v[0], v[1], v[2]);
        }
        stl += "endloop\nendfacet\n";
    }
    stl += "endsolid box\n";
    std::fs::write(dir.join("meshes").join("foot.stl"), stl).unwrap();
    let text = robot(
        r#"<link name="foot"><collision><origin xyz="0 0 -0.1"/><geometry>
             <mesh filename="meshes/foot.stl" scale="0.2 0.1 0.02"/></geometry></collision>
           <collision><geometry><mesh filename="package://nowhere/meshes/gone.dae"/></geometry></collision>
           <collision><geometry><heightfield/></geometry></collision></link>
           <joint name="fix" type="fixed"><parent link="base"/><child link="foot"/></joint>"#,
    );
    let path = dir.join("r.urdf");
    std::fs::write(&path, &text).unwrap();
    let m = model_from_urdf_file(&path, &UrdfOptions::default()).unwrap();
    assert_eq!(m.collisions.len(), 1);
    let Shape::ConvexHull { vertices } = &m.collisions[0].shape else {
        panic!("{:?}", m.collisions[0].shape)
    };
    assert_eq!(vertices.len(), 8);
    let top = vertices.iter().map(|v| v[0]).fold(0.0, f64::max);
    assert!((top - 0.2).abs() < 1e-12, "scale applied: {top}");
    assert!(
        m.warnings
            .iter()
            .any(|w| w.contains("package://nowhere/meshes/gone.dae") && w.contains("not loaded")),
        "{:?}",
        m.warnings
    );
    assert!(m.warnings.iter().any(|w| w.contains("<heightfield>")));
    // From text there is no folder to resolve "meshes/foot.stl" against: a warning, not an error.
    let t = load(&text).unwrap();
    assert!(t.collisions.is_empty() && t.warnings.iter().any(|w| w.contains("foot.stl")));
    let zero_scale = text.replace("0.2 0.1 0.02", "0 1 1");
    assert!(load(&zero_scale).unwrap_err().to_string().contains("scale"));
    // Four numbers: urdfdom drops the collision element (Pinocchio loads without it), so do we.
    let four = text.replace("0.2 0.1 0.02", "0.2 0.1 0.02 1");
    std::fs::write(&path, &four).unwrap();
    let m = model_from_urdf_file(&path, &UrdfOptions::default()).unwrap();
    assert!(m.collisions.is_empty());
    assert!(
        m.warnings.iter().any(|w| w.contains("link \"foot\"")
            && w.contains("scale=\"0.2 0.1 0.02 1\"")
            && w.contains("dropped")),
        "{:?}",
        m.warnings
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn what_urdfdom_reads_past_loads_with_a_warning() {
    // An XML declaration after blank lines (XML wants it first; TinyXML reads past them).
    let text = format!(
        "\n  \n{}",
        robot(&format!(
            "{}{}",
            link(
                "a",
                "1",
                r#"ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01""#
            ),
            joint("j", "revolute", "a")
        ))
    );
    let m = load(&text).unwrap();
    assert_eq!(m.joint_names(), ["j"]);
    assert!(
        m.warnings
            .iter()
            .any(|w| w.contains("<?xml") && w.contains("blank")),
        "{:?}",
        m.warnings
    );
    // lower > upper: PyBullet's "no limit".
    let swapped = text.replace(r#"lower="-1" upper="1""#, r#"lower="0" upper="-1""#);
    let m = load(&swapped).unwrap();
    assert_eq!(
        (m.bodies[1].lower, m.bodies[1].upper),
        (f64::NEG_INFINITY, f64::INFINITY)
    );
    assert_eq!(m.bodies[1].effort, 1.0, "the effort limit is kept");
    assert!(
        m.warnings
            .iter()
            .any(|w| w.contains("joint \"j\"") && w.contains("lower > upper")),
        "{:?}",
        m.warnings
    );
}
