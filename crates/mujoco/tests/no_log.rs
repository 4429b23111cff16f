//! MuJoCo's default handlers append to MUJOCO_LOG.TXT in the working directory. This file holds a
//! single test (its own process), so changing the working directory races with nothing.
use mujoco::{Data, Error, Model};

#[test]
fn no_mujoco_log_is_written() {
    let dir = tempfile::tempdir().unwrap();
    std::env::set_current_dir(dir.path()).unwrap();
    let log = dir.path().join("MUJOCO_LOG.TXT");

    // Load errors: parse, schema, compiler ("Stack overflow"), missing file.
    for xml in [
        "<mujoco><worldbody><body></mujoco>",
        "<mujoco><worldbody><geom size='1' bogus='2'/></worldbody></mujoco>",
        "<mujoco><size nstack='1'/><worldbody><body><joint/><geom size='1'/></body></worldbody></mujoco>",
    ] {
        assert!(matches!(Model::from_xml_str(xml), Err(Error::Load { .. })));
    }
    assert!(Model::from_xml_file("missing.xml").is_err());

    // A warning (BADQACC) during a step, a trapped engine error, and a warning raised outside
    // any guard (goes to the global handler the shim installed).
    let m = Model::from_xml_str("<mujoco><worldbody><body><joint type='slide'/><geom size='.1' mass='1'/></body></worldbody></mujoco>")
        .unwrap();
    let mut d = Data::new(&m).unwrap();
    d.qfrc_applied_mut()[0] = 1e30;
    assert!(matches!(d.step(), Err(Error::Warning { .. })));
    assert!(mujoco::force_error_for_tests().is_err());
    unsafe { mujoco::sys::mju_warning(c"unguarded warning".as_ptr()) };

    let found: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert!(!log.exists(), "MuJoCo wrote {}; directory holds {found:?}", log.display());
    assert!(found.is_empty(), "unexpected files in the working directory: {found:?}");
}
