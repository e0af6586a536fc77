//! Collision meshes: resolving `<mesh filename>` to a file the way Pinocchio's `package_dirs`
//! does, reading it (STL, OBJ, COLLADA through the `mesh-loader` crate) and reducing it to the
//! vertices of its convex hull (parry's quickhull), which is what the simulator collides with.
//!
//! Hulls are cached per file (path, size, modification time) for the life of the process, so a
//! robot loaded again — every walk of a sweep builds its model — reads no mesh twice.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::SystemTime;

use rapier3d_f64::parry::math::Vector;
use rapier3d_f64::parry::shape::ConvexPolyhedron;

/// Largest mesh file read [bytes].
pub const MAX_MESH_BYTES: u64 = 256 << 20;
/// Hulls kept in the process-wide cache, at most (it is emptied when full).
const CACHE_ENTRIES: usize = 4096;

/// Vertices of a convex hull [m] (in the mesh's own frame and units, unscaled).
pub type Hull = Arc<[[f64; 3]]>;

/// Where `filename` (as written in the URDF) is on disk, trying in order:
/// * `package://PKG/rest` (and `model://`): `dir/PKG/rest` for each package dir, or `dir/rest`
///   for a dir that is itself named PKG; then the same for each folder above the URDF;
/// * `file:///abs/path`: that path;
/// * a relative path: against the URDF's folder, then each package dir;
/// * an absolute path: itself.
///
/// `package_dirs` are the caller's, then `ROS_PACKAGE_PATH`'s. `Err` says what was tried.
pub fn resolve(
    filename: &str,
    urdf_dir: Option<&Path>,
    package_dirs: &[PathBuf],
) -> Result<PathBuf, String> {
    let exists = |p: &Path| p.is_file();
    if let Some((scheme, rest)) = filename.split_once("://") {
        match scheme {
            "package" | "model" => {
                // "package:///pkg/..." (an empty host) is common: Pinocchio reads it as well.
                let rest = rest.trim_start_matches('/');
                let (package, inner) = rest.split_once('/').unwrap_or((rest, ""));
                // Last, the folders above the URDF (a description unpacked as a whole).
                let above = urdf_dir.into_iter().flat_map(Path::ancestors);
                for dir in package_dirs.iter().map(PathBuf::as_path).chain(above) {
                    let candidate = dir.join(rest);
                    if exists(&candidate) {
                        return Ok(candidate);
                    }
                    if dir.file_name().is_some_and(|n| n == package) {
                        let candidate = dir.join(inner);
                        if exists(&candidate) {
                            return Ok(candidate);
                        }
                    }
                }
                return Err(if package_dirs.is_empty() {
                    "not found above the URDF, and no package directory is given (pass \
                     package_dirs=[...] or set ROS_PACKAGE_PATH)"
                        .to_string()
                } else {
                    format!(
                        "not found in the package directories {:?}",
                        package_dirs
                            .iter()
                            .map(|d| d.display().to_string())
                            .collect::<Vec<_>>()
                    )
                });
            }
            "file" => {
                let p = PathBuf::from(rest);
                return if exists(&p) {
                    Ok(p)
                } else {
                    Err("no such file".into())
                };
            }
            other => return Err(format!("the scheme {other:?}:// is not supported")),
        }
    }
    let path = Path::new(filename);
    if path.is_absolute() {
        return if exists(path) {
            Ok(path.to_path_buf())
        } else {
            Err("no such file".into())
        };
    }
    for dir in urdf_dir
        .into_iter()
        .chain(package_dirs.iter().map(PathBuf::as_path))
    {
        let candidate = dir.join(path);
        if exists(&candidate) {
            return Ok(candidate);
        }
    }
    Err("not found next to the URDF or in the package directories".into())
}

/// The package directories to search: the caller's, then those of `ROS_PACKAGE_PATH`.
pub fn package_dirs(given: &[PathBuf]) -> Vec<PathBuf> {
    let mut dirs = given.to_vec();
    if let Some(ros) = std::env::var_os("ROS_PACKAGE_PATH") {
        dirs.extend(std::env::split_paths(&ros).filter(|p| !p.as_os_str().is_empty()));
    }
    dirs
}

type Key = (PathBuf, u64, Option<SystemTime>);

fn cache() -> &'static Mutex<HashMap<Key, Hull>> {
    static CACHE: OnceLock<Mutex<HashMap<Key, Hull>>> = OnceLock::new();
    CACHE.get_or_init(|| Mutex::new(HashMap::new()))
}

/// The convex hull of the mesh file at `path` (cached). `Err` is the reason, for a warning.
pub fn hull(path: &Path) -> Result<Hull, String> {
    let meta = std::fs::metadata(path).map_err(|e| format!("cannot read it: {e}"))?;
    if meta.len() > MAX_MESH_BYTES {
        return Err(format!(
            "it is {} bytes; at most {MAX_MESH_BYTES} are read",
            meta.len()
        ));
    }
    let key = (path.to_path_buf(), meta.len(), meta.modified().ok());
    if let Some(h) = cache().lock().unwrap_or_else(|e| e.into_inner()).get(&key) {
        return Ok(h.clone());
    }
    let hull = compute(path)?;
    let mut cache = cache().lock().unwrap_or_else(|e| e.into_inner());
    if cache.len() >= CACHE_ENTRIES {
        cache.clear();
    }
    cache.insert(key, hull.clone());
    Ok(hull)
}

/// True for a binary STL (size 84 + 50 n for the n triangles its header announces) that
/// begins with "solid", the ASCII keyword.
fn is_binary_stl_named_solid(bytes: &[u8]) -> bool {
    if bytes.len() < 84 || !bytes.starts_with(b"solid") {
        return false;
    }
    let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64;
    bytes.len() as u64 == 84 + 50 * n
}

/// Reads the mesh and computes its hull (panics of either library become an `Err`).
fn compute(path: &Path) -> Result<Hull, String> {
    let mut bytes = std::fs::read(path).map_err(|e| format!("cannot read it: {e}"))?;
    if is_binary_stl_named_solid(&bytes) {
        // A binary STL whose 80-byte header starts with "solid" (CAD exporters write that)
        // would be read as ASCII: blank the header, which binary STL ignores anyway.
        bytes[..5].fill(b' ');
    }
    let outcome = std::panic::catch_unwind(|| -> Result<Hull, String> {
        let scene = mesh_loader::Loader::default()
            .load_from_slice(&bytes, path)
            .map_err(|e| format!("cannot parse it: {e}"))?;
        // STL repeats every vertex once per triangle: hull each distinct point once.
        let mut seen = std::collections::HashSet::new();
        let mut points = Vec::new();
        for mesh in &scene.meshes {
            for v in &mesh.vertices {
                if !v.iter().all(|x| x.is_finite()) {
                    return Err("it has non-finite vertices".into());
                }
                if seen.insert(v.map(f32::to_bits)) {
                    points.push(Vector::new(v[0] as f64, v[1] as f64, v[2] as f64));
                }
            }
        }
        if points.is_empty() {
            return Err("it has no vertices".into());
        }
        // The polyhedron the simulator builds: a flat or degenerate mesh has none.
        let hull = ConvexPolyhedron::from_convex_hull(&points).ok_or_else(|| {
            format!(
                "its {} vertices have no convex hull (degenerate: a point or a line)",
                points.len()
            )
        })?;
        Ok(hull.points().iter().map(|v| [v.x, v.y, v.z]).collect())
    });
    outcome.unwrap_or_else(|_| Err("the mesh reader failed on it (a malformed file?)".into()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ascii_stl(facets: &[[[f32; 3]; 3]]) -> String {
        let mut s = String::from("solid t\n");
        for f in facets {
            s += "facet normal 0 0 0\nouter loop\n";
            for v in f {
                s += &format!("vertex {} {} {}\n", v[0], v[1], v[2]);
            }
            s += "endloop\nendfacet\n";
        }
        s + "endsolid t\n"
    }

    #[test]
    fn resolves_like_pinocchio_and_hulls_a_tetrahedron() {
        let dir = std::env::temp_dir().join(format!("gzmp-mesh-test-{}", std::process::id()));
        let pkg = dir.join("share").join("my_robot").join("meshes");
        std::fs::create_dir_all(&pkg).unwrap();
        let (o, x, y, z) = ([0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
        let stl = ascii_stl(&[[o, x, y], [o, x, z], [o, y, z], [x, y, z]]);
        std::fs::write(pkg.join("t.stl"), &stl).unwrap();
        let share = dir.join("share");
        let found = resolve(
            "package://my_robot/meshes/t.stl",
            None,
            std::slice::from_ref(&share),
        )
        .unwrap();
        assert_eq!(found, pkg.join("t.stl"));
        // a package dir that is the package itself
        let inside = resolve(
            "package://my_robot/meshes/t.stl",
            None,
            &[share.join("my_robot")],
        );
        assert_eq!(inside.unwrap(), pkg.join("t.stl"));
        let above = resolve(
            "package://my_robot/meshes/t.stl",
            Some(&share.join("my_robot").join("urdf")),
            &[],
        );
        assert_eq!(above.unwrap(), pkg.join("t.stl"));
        let relative = resolve("meshes/t.stl", Some(&share.join("my_robot")), &[]).unwrap();
        assert_eq!(relative, pkg.join("t.stl"));
        let url = format!("file://{}", pkg.join("t.stl").display());
        assert_eq!(resolve(&url, None, &[]).unwrap(), pkg.join("t.stl"));
        assert!(resolve(
            "package://my_robot/none.stl",
            None,
            std::slice::from_ref(&share)
        )
        .is_err());
        assert!(resolve("package://x/y.stl", None, &[])
            .unwrap_err()
            .contains("package_dirs"));
        assert!(resolve("http://x/y.stl", None, &[])
            .unwrap_err()
            .contains("scheme"));
        let h = hull(&found).unwrap();
        assert_eq!(h.len(), 4);
        assert!(Arc::ptr_eq(&h, &hull(&found).unwrap()), "cached");
        let mut binary = b"solid exported by CAD".to_vec();
        binary.resize(80, b' ');
        binary.extend_from_slice(&4u32.to_le_bytes());
        for f in [[o, x, y], [o, x, z], [o, y, z], [x, y, z]] {
            binary.extend_from_slice(&[0u8; 12]);
            for v in f {
                for c in v {
                    binary.extend_from_slice(&c.to_le_bytes());
                }
            }
            binary.extend_from_slice(&[0u8; 2]);
        }
        std::fs::write(pkg.join("binary.stl"), &binary).unwrap();
        assert_eq!(hull(&pkg.join("binary.stl")).unwrap().len(), 4);
        let triple = resolve(
            "package:///my_robot/meshes/t.stl",
            None,
            std::slice::from_ref(&share),
        );
        assert_eq!(triple.unwrap(), pkg.join("t.stl"));
        // a flat mesh is a flat polyhedron (parry collides with it); a line is nothing
        std::fs::write(pkg.join("flat.stl"), ascii_stl(&[[o, x, y]])).unwrap();
        assert_eq!(hull(&pkg.join("flat.stl")).unwrap().len(), 3);
        std::fs::write(pkg.join("line.stl"), ascii_stl(&[[o, x, [2.0, 0.0, 0.0]]])).unwrap();
        assert!(hull(&pkg.join("line.stl"))
            .unwrap_err()
            .contains("degenerate"));
        std::fs::write(pkg.join("junk.stl"), "solid x\nfacet oops").unwrap();
        assert!(hull(&pkg.join("junk.stl")).is_err());
        std::fs::remove_dir_all(&dir).ok();
    }
}
