//! What users see when a world file is wrong.

use sim::World;

#[test]
fn messages_name_file_line_and_column() {
    let d = std::env::temp_dir().join(format!("sim-msg-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(
        d.join("bad.toml"),
        "resolution_m = 0.05\n[[segments]]\nfrom_m = [0, 0]\nto_m = [1, 0]\nthicknes_m = 3\n",
    )
    .unwrap();
    std::fs::write(d.join("bad2.toml"), "resolution_m = 0.05\ntrajectory = \"bad.traj\"\n").unwrap();
    std::fs::write(d.join("bad.traj"), "0 0 0\n2x 1 0\n").unwrap();
    let e = format!("{}", World::load(&d.join("bad.toml")).unwrap_err());
    println!("{e}");
    assert!(e.contains("bad.toml:5:1:") && e.contains("thicknes_m"), "{e}");
    let e = format!("{}", World::load(&d.join("bad2.toml")).unwrap_err());
    println!("{e}");
    assert!(e.contains("bad.traj:2:4:"), "{e}");
    std::fs::remove_dir_all(&d).ok();
}
