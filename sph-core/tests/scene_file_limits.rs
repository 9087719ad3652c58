//! `Scene::from_file` refuses oversized scene files without reading them whole.

use std::path::Path;
use std::time::Instant;

use sph_core::scene::limits::MAX_SCENE_FILE_BYTES;
use sph_core::scene::Scene;

/// A sparse 2 GB file: refused from its size alone, naming the file, the size and the cap
/// (a whole read would allocate 2 GB).
#[test]
fn huge_scene_file_is_refused_by_its_size() {
    let dir = std::env::temp_dir().join(format!("sph-scene-limits-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("huge.toml");
    let f = std::fs::File::create(&path).unwrap();
    f.set_len(2 << 30).unwrap();
    drop(f);
    let t = Instant::now();
    let e = Scene::from_file(&path).unwrap_err();
    let took = t.elapsed();
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(took.as_secs_f64() < 1.0, "took {took:?}");
    assert_eq!(e.file, path.display().to_string());
    assert!(e.field.is_empty(), "{e}");
    assert!(e.reason.contains(&format!("{} bytes", 2u64 << 30)), "{e}");
    assert!(e.reason.contains(&format!("{MAX_SCENE_FILE_BYTES} bytes")), "{e}");
}

/// `/dev/zero` reports no size and never ends: the bounded read stops one byte past the cap.
#[test]
fn endless_scene_file_is_refused_after_the_cap() {
    let path = Path::new("/dev/zero");
    if !path.exists() {
        eprintln!("no /dev/zero here: nothing to test");
        return;
    }
    let t = Instant::now();
    let e = Scene::from_file(path).unwrap_err();
    assert!(t.elapsed().as_secs_f64() < 5.0, "took {:?}", t.elapsed());
    assert_eq!(e.file, "/dev/zero");
    assert!(
        e.reason
            .contains(&format!("more than {MAX_SCENE_FILE_BYTES} bytes")),
        "{e}"
    );
}

/// A missing file still names the file and the cause.
#[test]
fn missing_scene_file_names_the_file() {
    let e = Scene::from_file(Path::new("/nonexistent/scene.toml")).unwrap_err();
    assert_eq!(e.file, "/nonexistent/scene.toml");
    assert!(e.reason.contains("cannot read the scene file"), "{e}");
}
