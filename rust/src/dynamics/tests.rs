//! Identity checks of the dynamics on a small branching tree with every joint kind.

use super::aba::aba;
use super::centroidal::{centroidal_map, centroidal_map_dot_v, com_jacobian, momentum_at};
use super::configuration::{difference, integrate, random_configuration, SplitMix64};
use super::crba::{crba, crba_world};
use super::kinematics::{frame_jacobian, frame_placement, placements, Reference};
use super::rnea::{rnea, Gravity};
use super::spatial::{Motion, V3};
use super::urdf::{model_from_urdf_str, UrdfOptions};
use super::{Data, Model};

pub const TREE: &str = r#"<robot name="tree">
  <link name="base"><inertial><origin xyz="0.01 0.02 -0.03" rpy="0.1 0.2 0.3"/><mass value="3"/>
    <inertia ixx="0.05" ixy="0.001" ixz="0" iyy="0.04" iyz="0.002" izz="0.03"/></inertial></link>
  <link name="a1"><inertial><origin xyz="0.1 0 0"/><mass value="1.2"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.012" iyz="0" izz="0.008"/></inertial></link>
  <link name="a2"><inertial><origin xyz="0 0.05 0.1" rpy="0.3 0 0"/><mass value="0.7"/>
    <inertia ixx="0.004" ixy="0.0001" ixz="0" iyy="0.005" iyz="0" izz="0.003"/></inertial></link>
  <link name="a2_tip"><inertial><origin xyz="0 0 0.02"/><mass value="0.2"/>
    <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0001"/></inertial></link>
  <link name="sole"/>
  <link name="b1"><inertial><origin xyz="0 0 -0.1"/><mass value="0.9"/>
    <inertia ixx="0.006" ixy="0" ixz="0.0003" iyy="0.007" iyz="0" izz="0.002"/></inertial></link>
  <link name="b2"><inertial><origin xyz="0.02 0 0"/><mass value="0.5"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.0015"/></inertial></link>
  <joint name="j_a1" type="revolute"><parent link="base"/><child link="a1"/>
    <origin xyz="0.1 0.05 0" rpy="0 0.2 0"/><axis xyz="0 0.6 0.8"/><limit lower="-1" upper="1.5" effort="10" velocity="5"/></joint>
  <joint name="j_a2" type="continuous"><parent link="a1"/><child link="a2"/>
    <origin xyz="0.2 0 0.05" rpy="0.4 0 -0.3"/><axis xyz="1 0 0"/></joint>
  <joint name="j_tip" type="fixed"><parent link="a2"/><child link="a2_tip"/><origin xyz="0 0.1 0.2" rpy="0 0 1"/></joint>
  <joint name="j_sole" type="fixed"><parent link="a2_tip"/><child link="sole"/><origin xyz="0 0 -0.05"/></joint>
  <joint name="j_b1" type="prismatic"><parent link="base"/><child link="b1"/>
    <origin xyz="-0.1 -0.05 0"/><axis xyz="0.3 -0.4 0.866"/><limit lower="-0.2" upper="0.2" effort="50" velocity="1"/></joint>
  <joint name="j_b2" type="revolute"><parent link="b1"/><child link="b2"/>
    <origin xyz="0 0 -0.2" rpy="-0.5 0.1 0"/><axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="5" velocity="3"/></joint>
</robot>"#;

fn tree(floating: bool) -> Model {
    model_from_urdf_str(
        TREE,
        &UrdfOptions {
            floating_base: floating,
            ..Default::default()
        },
    )
    .unwrap()
}

fn random_vector(rng: &mut SplitMix64, n: usize) -> Vec<f64> {
    (0..n).map(|_| 2.0 * rng.uniform() - 1.0).collect()
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn structure_and_sizes() {
    let m = tree(true);
    assert_eq!((m.nq, m.nv), (7 + 1 + 2 + 1 + 1, 6 + 4));
    assert_eq!(m.joint_names(), ["j_a1", "j_a2", "j_b1", "j_b2"]);
    assert!(
        (m.mass() - 6.5).abs() < 1e-12,
        "fixed children are merged: {}",
        m.mass()
    );
    assert!(m.frame_index("sole").is_some());
    let fixed = tree(false);
    assert_eq!((fixed.nq, fixed.nv), (5, 4));
}

/// [`tree`] with an armature of `armature` × (1 + k) on its k-th joint [kg·m²].
fn tree_with_armature(floating: bool, armature: f64) -> Model {
    let mut m = tree(floating);
    let joints: Vec<(String, f64)> = m
        .joint_names()
        .into_iter()
        .enumerate()
        .map(|(k, n)| (n, armature * (1 + k) as f64))
        .collect();
    m.set_armature(&joints).unwrap();
    m
}

#[test]
fn aba_inverts_rnea_and_crba_matches_rnea() {
    for (floating, armature) in [(true, 0.0), (false, 0.0), (true, 0.3), (false, 0.05)] {
        let m = tree_with_armature(floating, armature);
        let mut d = Data::new(&m);
        let mut rng = SplitMix64::new(3);
        for _ in 0..5 {
            let q = random_configuration(&m, &mut rng);
            let v = random_vector(&mut rng, m.nv);
            let a = random_vector(&mut rng, m.nv);
            rnea(&m, &mut d, &q, &v, &a, None, Gravity::Included);
            let tau = d.out.clone();
            aba(&m, &mut d, &q, &v, &tau, None).unwrap();
            assert!(
                max_abs_diff(&d.out, &a) < 1e-10,
                "ABA∘RNEA: {:?} vs {:?}",
                d.out,
                a
            );
            let mut mass = vec![0.0; m.nv * m.nv];
            crba(&m, &mut d, &q, &mut mass);
            let zero = vec![0.0; m.nv];
            rnea(&m, &mut d, &q, &zero, &zero, None, Gravity::Included);
            let g = d.out.clone();
            for i in 0..m.nv {
                let mut e = zero.clone();
                e[i] = 1.0;
                rnea(&m, &mut d, &q, &zero, &e, None, Gravity::Included);
                for r in 0..m.nv {
                    let col = d.out[r] - g[r];
                    assert!((mass[r * m.nv + i] - col).abs() < 1e-10, "M[{r},{i}]");
                    assert!((mass[r * m.nv + i] - mass[i * m.nv + r]).abs() < 1e-12);
                }
            }
        }
    }
}

#[test]
fn the_com_jacobian_is_the_centroidal_maps_linear_rows_over_the_mass() {
    for floating in [true, false] {
        let m = tree(floating);
        let mut d = Data::new(&m);
        let mut rng = SplitMix64::new(5);
        for _ in 0..5 {
            let q = random_configuration(&m, &mut rng);
            let mut ag = vec![0.0; 6 * m.nv];
            centroidal_map(&m, &mut d, &q, &mut ag);
            let mut jc = vec![f64::NAN; 3 * m.nv];
            let mut moments = vec![(0.0, V3::zeros()); m.bodies.len()];
            placements(&m, &mut d, &q);
            com_jacobian(&m, &d, &mut moments, &mut jc);
            for (a, b) in jc.iter().zip(&ag[..3 * m.nv]) {
                // The same arithmetic: equal to the last bit.
                assert_eq!(*a, b / m.mass());
            }
        }
    }
}

#[test]
fn the_world_frame_crba_is_the_crba() {
    for (floating, armature) in [(true, 0.0), (false, 0.0), (true, 0.3)] {
        let m = tree_with_armature(floating, armature);
        let mut d = Data::new(&m);
        let mut rng = SplitMix64::new(5);
        let (mut ag, mut subspace) = (vec![0.0; 6 * m.nv], vec![Motion::zero(); m.nv]);
        for _ in 0..5 {
            let q = random_configuration(&m, &mut rng);
            let (mut mass, mut world) = (vec![0.0; m.nv * m.nv], vec![1.0; m.nv * m.nv]);
            crba(&m, &mut d, &q, &mut mass);
            centroidal_map(&m, &mut d, &q, &mut ag);
            crba_world(&m, &d, &mut subspace, &mut world);
            let scale = mass.iter().fold(0.0_f64, |s, x| s.max(x.abs()));
            assert!(
                max_abs_diff(&mass, &world) < 1e-13 * scale,
                "{mass:?} vs {world:?}"
            );
        }
    }
}

#[test]
fn momentum_is_the_centroidal_map_times_v() {
    let m = tree(true);
    let mut d = Data::new(&m);
    let mut rng = SplitMix64::new(11);
    let q = random_configuration(&m, &mut rng);
    let v = random_vector(&mut rng, m.nv);
    let h = momentum_at(&m, &mut d, &q, &v).to_array();
    let mut ag = vec![0.0; 6 * m.nv];
    centroidal_map(&m, &mut d, &q, &mut ag);
    for r in 0..6 {
        let hv: f64 = (0..m.nv).map(|c| ag[r * m.nv + c] * v[c]).sum();
        assert!((hv - h[r]).abs() < 1e-12, "row {r}");
    }
    // Ȧ_g v by central differences of h along the motion with a = 0.
    let eps = 1e-6;
    let (mut qp, mut qm) = (vec![0.0; m.nq], vec![0.0; m.nq]);
    integrate(&m, &q, &v, eps, &mut qp);
    integrate(&m, &q, &v, -eps, &mut qm);
    let hp = momentum_at(&m, &mut d, &qp, &v).to_array();
    let hm = momentum_at(&m, &mut d, &qm, &v).to_array();
    let dot = centroidal_map_dot_v(&m, &mut d, &q, &v).to_array();
    for r in 0..6 {
        let fd = (hp[r] - hm[r]) / (2.0 * eps);
        assert!(
            (fd - dot[r]).abs() < 1e-6 * (1.0 + fd.abs()),
            "row {r}: {fd} vs {}",
            dot[r]
        );
    }
}

#[test]
fn frame_jacobian_matches_finite_differences() {
    let m = tree(true);
    let mut d = Data::new(&m);
    let mut rng = SplitMix64::new(5);
    let q = random_configuration(&m, &mut rng);
    let f = m.frame_index("sole").unwrap();
    placements(&m, &mut d, &q);
    let mut jac = vec![0.0; 6 * m.nv];
    frame_jacobian(&m, &d, f, Reference::LocalWorldAligned, &mut jac);
    let x0 = frame_placement(&m, &d, f);
    let eps = 1e-7;
    for c in 0..m.nv {
        let mut dv = vec![0.0; m.nv];
        dv[c] = eps;
        let mut q1 = vec![0.0; m.nq];
        integrate(&m, &q, &dv, 1.0, &mut q1);
        placements(&m, &mut d, &q1);
        let x1 = frame_placement(&m, &d, f);
        let dp = (x1.trans - x0.trans) / eps;
        let dr = x1.rot * x0.rot.transpose();
        let w = nalgebra::Vector3::new(
            dr[(2, 1)] - dr[(1, 2)],
            dr[(0, 2)] - dr[(2, 0)],
            dr[(1, 0)] - dr[(0, 1)],
        ) / (2.0 * eps);
        for r in 0..3 {
            assert!((jac[r * m.nv + c] - dp[r]).abs() < 1e-5, "lin {r},{c}");
            assert!((jac[(r + 3) * m.nv + c] - w[r]).abs() < 1e-5, "ang {r},{c}");
        }
    }
}

#[test]
fn integrate_and_difference_are_inverse() {
    let m = tree(true);
    let mut rng = SplitMix64::new(9);
    let q0 = random_configuration(&m, &mut rng);
    let v = random_vector(&mut rng, m.nv);
    let mut q1 = vec![0.0; m.nq];
    integrate(&m, &q0, &v, 0.7, &mut q1);
    let mut back = vec![0.0; m.nv];
    difference(&m, &q0, &q1, &mut back);
    let expected: Vec<f64> = v.iter().map(|x| x * 0.7).collect();
    assert!(
        max_abs_diff(&back, &expected) < 1e-12,
        "{back:?} vs {expected:?}"
    );
}

#[test]
fn malformed_models_name_the_culprit() {
    let cases = [
        (
            TREE.replace(r#"<mass value="1.2"/>"#, r#"<mass value="-1.2"/>"#),
            "a1",
        ),
        (
            TREE.replace(r#"<axis xyz="1 0 0"/>"#, r#"<axis xyz="0 0 0"/>"#),
            "j_a2",
        ),
        (
            TREE.replace(r#"<parent link="b1"/>"#, r#"<parent link="nope"/>"#),
            "nope",
        ),
        ("<robot".to_string(), "URDF"),
        (String::new(), "empty"),
    ];
    for (text, fragment) in cases {
        let err = model_from_urdf_str(&text, &UrdfOptions::default())
            .unwrap_err()
            .to_string();
        assert!(err.contains(fragment), "{fragment:?} not in {err:?}");
    }
}

#[test]
fn questionable_inertia_warns_and_strict_refuses() {
    // The triangle inequality violated: computed with a warning, refused with `strict`.
    let text = TREE.replace(
        r#"ixx="0.01" ixy="0" ixz="0" iyy="0.012""#,
        r#"ixx="0.001" ixy="0" ixz="0" iyy="0.012""#,
    );
    let m = model_from_urdf_str(&text, &UrdfOptions::default()).unwrap();
    assert_eq!(m.warnings.len(), 1);
    assert!(m.warnings[0].contains("\"a1\"") && m.warnings[0].contains("triangle"));
    let strict = UrdfOptions {
        strict: true,
        ..Default::default()
    };
    let err = model_from_urdf_str(&text, &strict).unwrap_err().to_string();
    assert!(err.contains("a1") && err.contains("triangle"), "{err}");
    assert!(tree(true).warnings.is_empty());
}

#[test]
fn armature_adds_to_the_mass_matrix_diagonal_only() {
    let mut m = tree(true);
    let mut d = Data::new(&m);
    let q = random_configuration(&m, &mut SplitMix64::new(9));
    let mut plain = vec![0.0; m.nv * m.nv];
    crba(&m, &mut d, &q, &mut plain);
    let name = m.joint_names()[1].clone();
    m.set_armature(&[(name.clone(), 0.25)]).unwrap();
    let mut with = vec![0.0; m.nv * m.nv];
    crba(&m, &mut d, &q, &mut with);
    let b = m.bodies.iter().find(|b| b.joint_name == name).unwrap();
    for r in 0..m.nv {
        for c in 0..m.nv {
            let expected = if r == b.idx_v && c == b.idx_v {
                0.25
            } else {
                0.0
            };
            assert!((with[r * m.nv + c] - plain[r * m.nv + c] - expected).abs() < 1e-12);
        }
    }
    assert!(m.set_armature(&[("nope".into(), 1.0)]).is_err());
    assert!(m.set_armature(&[(name, -1.0)]).is_err());
}
