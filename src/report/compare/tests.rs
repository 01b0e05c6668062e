use std::path::Path;

use crate::Precision;
use crate::frame::Frame;
use crate::scene::Scene;

use super::*;

#[test]
fn sides_parse() {
    let s: Side = "cpu:f64".parse().unwrap();
    assert_eq!(
        s.target,
        Target::Cpu {
            precision: Some(Precision::F64)
        }
    );
    assert_eq!(s.label, "cpu:f64");
    assert!(!s.in_child());
    let s: Side = "gpu0=vulkan:0".parse().unwrap();
    assert_eq!((s.label.as_str(), s.spec.as_str()), ("gpu0", "vulkan:0"));
    let s: Side = "icd:/x/lvp_icd.x86_64.json".parse().unwrap();
    assert_eq!(s.label, "icd:lvp_icd.x86_64.json");
    assert_eq!(s.target, Target::Vulkan { device: None });
    assert!(s.in_child());
    assert_eq!(
        s.child_env(),
        [
            ("VK_DRIVER_FILES".into(), "/x/lvp_icd.x86_64.json".into()),
            ("VK_ICD_FILENAMES".into(), "/x/lvp_icd.x86_64.json".into())
        ]
    );
    let s: Side = "icd:/a:b/x.JSON:llvm".parse().unwrap();
    assert_eq!(s.icd.as_deref(), Some(Path::new("/a:b/x.JSON")));
    assert_eq!(
        s.target,
        Target::Vulkan {
            device: Some("llvm".into())
        }
    );
    let s: Side = "env:A=1,B_2=x:icd:/m.json".parse().unwrap();
    assert_eq!(s.env.len(), 2);
    assert_eq!(s.child_env().len(), 4);
    assert_eq!(s.label, "env:A=1,B_2=x:icd:/m.json");
    let s: Side = "env:RAYON_NUM_THREADS=1:cpu".parse().unwrap();
    assert_eq!(s.target.spec(), "cpu");
    for bad in [
        "",
        "gpu",
        "cpu:f16",
        "vulkan:",
        "icd:",
        "env:A=1",
        "env:1A=2:cpu",
        "env:A:cpu",
        "=cpu",
    ] {
        let e = bad.parse::<Side>().unwrap_err().to_string();
        assert!(e.starts_with(&format!("--side '{bad}'")), "{bad}: {e}");
    }
}

#[test]
fn failing_thresholds_are_named() {
    let a = SideRender::from_frame(1, "a", Frame::new(4, 3));
    let mut fb = Frame::new(4, 3);
    fb.color[5] = [0.5, 0.0, 0.0, 0.0];
    let b = SideRender::from_frame(2, "b", fb);
    let t = Thresholds {
        max_rmse: Some(1e-3),
        max_interior_pixels: Some(0),
    };
    let p = pair_report(&a, &b, 1e-4, &t).unwrap();
    assert!(!p.pass);
    assert_eq!(p.failures.len(), 2, "{:?}", p.failures);
    assert!(p.failures[0].contains("--max-rmse"));
    assert!(p.failures[1].contains("--max-interior-pixels 0"));
    let loose = Thresholds {
        max_rmse: Some(1.0),
        max_interior_pixels: Some(1),
    };
    assert!(pair_report(&a, &b, 1e-4, &loose).unwrap().pass);
    assert!((p.percent.interior_differ - 100.0 / 12.0).abs() < 1e-9);
}

#[test]
fn validation_problems_and_leaks_make_a_side_unclean() {
    let mut a = SideRender::from_frame(1, "a", Frame::new(2, 2));
    let b = SideRender::from_frame(2, "b", Frame::new(2, 2));
    let s = CompareSettings::default();
    let scene = Scene::seed();
    let clean = build_report(
        "s",
        &scene,
        &s,
        0.0,
        Thresholds::default(),
        &[a.clone(), b.clone()],
    );
    assert!(clean.unwrap().unclean_sides().is_empty());
    a.info.validation = Some(ValidationSummary {
        messages: 3,
        problems: vec!["[Error validation] VUID-x: bad".into()],
    });
    a.info.teardown_clean = Some(false);
    let r = build_report("s", &scene, &s, 0.0, Thresholds::default(), &[a, b]).unwrap();
    let lines = r.unclean_sides();
    assert_eq!(lines.len(), 2, "{lines:?}");
    assert!(
        lines[0].starts_with("side 1 'a': the validation layer reported 1")
            && lines[0].contains("VUID-x")
    );
    assert!(lines[1].contains("leaked"));
    assert!(table(&r).contains("VUID-x"));
}
