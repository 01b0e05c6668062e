use std::path::Path;

use crate::frame::Frame;
use crate::precision::Precision;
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
    let t = Limits {
        max_rmse: Some(1e-3),
        max_interior_pixels: Some(0),
        max_flips: None,
    };
    let p = pair_report(&a, &b, 1e-4, &t).unwrap();
    assert!(!p.pass);
    assert_eq!(p.verdict(), "FAIL");
    assert_eq!(p.failures.len(), 2, "{:?}", p.failures);
    assert!(p.failures[0].contains("--max-rmse"));
    assert!(p.failures[1].contains("--max-interior-pixels 0"));
    let loose = Limits {
        max_rmse: Some(1.0),
        max_interior_pixels: Some(1),
        max_flips: Some(0),
    };
    assert_eq!(pair_report(&a, &b, 1e-4, &loose).unwrap().verdict(), "pass");
    // No limit: nothing checked, which is not a pass.
    let none = pair_report(&a, &b, 1e-4, &Limits::default()).unwrap();
    assert!(none.pass && none.verdict() == "-");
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
        &PairChoice::All,
        &[a.clone(), b.clone()],
    );
    assert!(clean.unwrap().unclean_sides().is_empty());
    a.info.validation = Some(ValidationSummary {
        messages: 3,
        problems: vec!["[Error validation] VUID-x: bad".into()],
    });
    a.info.teardown_clean = Some(false);
    let all = PairChoice::All;
    let r = build_report("s", &scene, &s, 0.0, Thresholds::default(), &all, &[a, b]).unwrap();
    let lines = r.unclean_sides();
    assert_eq!(lines.len(), 2, "{lines:?}");
    assert!(
        lines[0].starts_with("side 1 'a': the validation layer reported 1")
            && lines[0].contains("VUID-x")
    );
    assert!(lines[1].contains("leaked"));
    assert!(table(&r).contains("VUID-x"));
}

fn frame_with(n: usize, value: f32) -> Frame {
    let mut f = Frame::new(10, 10);
    for i in 0..n {
        f.color[i] = [value, 0.0, 0.0, 1.0];
    }
    f
}

#[test]
fn pairs_are_chosen_and_checked() {
    assert_eq!(PairChoice::All.pairs(3).unwrap(), [(1, 2), (1, 3), (2, 3)]);
    assert_eq!(PairChoice::Reference(2).pairs(3).unwrap(), [(2, 1), (2, 3)]);
    assert_eq!(
        parse_pairs("1-3, 2-1").unwrap().pairs(3).unwrap(),
        [(1, 3), (2, 1)]
    );
    for (choice, says) in [
        (PairChoice::Reference(4), "no side 4"),
        (PairChoice::Listed(vec![(1, 1)]), "with itself"),
        (PairChoice::Listed(vec![(1, 2), (2, 1)]), "given twice"),
        (PairChoice::Listed(vec![(0, 2)]), "no side 0"),
    ] {
        let e = choice.pairs(3).unwrap_err().to_string();
        assert!(e.contains(says), "{choice:?}: {e}");
    }
    assert!(parse_pairs("1-x").is_err() && parse_pairs("12").is_err());
}

#[test]
fn thresholds_apply_to_every_pair_or_to_one() {
    let mut t = Thresholds::default();
    assert!(t.is_empty());
    t.add("--max-rmse", "1e-3", &set_rmse).unwrap();
    t.add("--max-rmse", "1-3=0.5", &set_rmse).unwrap();
    t.add("--max-flips", "2-3=4", &set_flips).unwrap();
    assert!(!t.is_empty());
    assert_eq!(t.for_pair(1, 2).max_rmse, Some(1e-3));
    assert_eq!(t.for_pair(3, 1).max_rmse, Some(0.5));
    assert_eq!(t.for_pair(2, 3).max_flips, Some(4));
    assert_eq!(t.for_pair(1, 2).max_flips, None);
    assert!(t.check_pairs(&[(1, 2), (1, 3), (2, 3)]).is_ok());
    let e = t.check_pairs(&[(1, 2), (1, 3)]).unwrap_err().to_string();
    assert!(e.contains("2-3, which is not compared"), "{e}");
    for (flag, v, set) in [
        (
            "--max-rmse",
            "-1",
            &set_rmse as &dyn Fn(&mut Limits, &str) -> _,
        ),
        ("--max-rmse", "1-2=nan", &set_rmse),
        ("--max-flips", "x", &set_flips),
        ("--max-interior-pixels", "1=2", &set_interior),
    ] {
        let e = Thresholds::default()
            .add(flag, v, set)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with(&format!("{flag} '{v}'")), "{e}");
    }
}

#[test]
fn the_referee_ranks_the_sides_and_same_drivers_are_warned_of() {
    let scene = Scene::seed();
    let s = CompareSettings {
        width: 10,
        height: 10,
        ..CompareSettings::default()
    };
    let mut renders = vec![
        SideRender::from_frame(1, "ref", frame_with(0, 0.0)),
        SideRender::from_frame(2, "far", frame_with(30, 0.5)),
        SideRender::from_frame(3, "near", frame_with(3, 0.5)),
        SideRender::from_frame(4, "same", frame_with(3, 0.5)),
    ];
    for r in &mut renders[2..] {
        r.info.device.device_uuid = "0011".into();
        r.info.device.driver_info = "Mesa 25.0.7".into();
        r.info.device.driver_version = "0.0.1".into();
    }
    renders[3].info.env = vec![("LP_NATIVE_VECTOR_WIDTH".into(), "128".into())];
    let r = build_report(
        "s",
        &scene,
        &s,
        1e-3,
        Thresholds::default(),
        &PairChoice::Reference(1),
        &renders,
    )
    .unwrap();
    assert_eq!(r.pairs.len(), 3);
    let order: Vec<&str> = r.ranking.iter().map(|e| e.label.as_str()).collect();
    assert_eq!(order, ["near", "same", "far"]);
    assert_eq!(r.ranking[2].interior_differ, 30);
    assert!(!r.checked && r.pass);
    let text = table(&r);
    assert!(
        text.contains("ranking by distance to the referee, side 1 'ref'"),
        "{text}"
    );
    assert!(text.contains("NO THRESHOLDS GIVEN"), "{text}");
    assert!(!text.contains("PASS"), "{text}");
    assert_eq!(r.warnings.len(), 1, "{:?}", r.warnings);
    assert!(
        r.warnings[0].starts_with("sides 3 'near' and 4 'same' are the same driver")
            && r.warnings[0].contains("UUID 0011")
            && r.warnings[0].contains("LP_NATIVE_VECTOR_WIDTH=128"),
        "{}",
        r.warnings[0]
    );
}

#[test]
fn labels_are_made_unique() {
    let mut sides: Vec<Side> = [
        "icd:/a/lvp_icd.json",
        "icd:/b/lvp_icd.json",
        "vulkan",
        "vulkan",
        "x=cpu",
    ]
    .iter()
    .map(|s| s.parse().unwrap())
    .collect();
    unique_labels(&mut sides).unwrap();
    let labels: Vec<&str> = sides.iter().map(|s| s.label.as_str()).collect();
    assert_eq!(
        labels,
        [
            "icd:a/lvp_icd.json",
            "icd:b/lvp_icd.json",
            "vulkan#3",
            "vulkan#4",
            "x"
        ]
    );
    let mut twice: Vec<Side> = ["x=cpu", "x=vulkan"]
        .iter()
        .map(|s| s.parse().unwrap())
        .collect();
    let e = unique_labels(&mut twice).unwrap_err().to_string();
    assert!(e.contains("'x' is given to sides 1 and 2"), "{e}");
}

#[test]
fn the_heat_scale_is_a_high_percentile_not_the_worst_pixel() {
    // 200 pixels differ by 1e-3, one by 0.9 (a swapped checker cell, say).
    let a = Frame::new(20, 20);
    let mut b = a.clone();
    for i in 0..200 {
        b.color[i][1] = 1e-3;
    }
    b.color[300][1] = 0.9;
    let (scale, rule) = heat_scale(&a, &b);
    assert_eq!((scale, rule.as_str()), (1e-3, "p99"));
    let (_, none) = heat_scale(&a, &a);
    assert_eq!(none, "none");
    let p = pair_report(
        &SideRender::from_frame(1, "a", a),
        &SideRender::from_frame(2, "b", b),
        0.0,
        &Limits::default(),
    )
    .unwrap();
    assert_eq!(scale_words(&p), "scale 1.0e-3 (p99; max 9.0e-1)");
}

#[test]
fn file_sides_parse_and_refuse_env() {
    let s: Side = "file:/x/run-1/sw.frame".parse().unwrap();
    assert_eq!(s.label, "file:sw.frame");
    assert!(!s.in_child());
    assert_eq!(s.target.spec(), "file:/x/run-1/sw.frame");
    assert!("file:".parse::<Side>().is_err());
    let e = "env:A=1:file:/x".parse::<Side>().unwrap_err().to_string();
    assert!(e.contains("saved frame"), "{e}");
}

#[test]
fn the_contact_sheet_names_each_sides_driver_and_version() {
    let mut a = SideRender::from_frame(1, "lavapipe", Frame::new(1, 1)).info;
    a.device.name = "llvmpipe (LLVM 15.0.6, 256 bits)".into();
    a.device.driver_name = "llvmpipe".into();
    a.device.driver_info = "Mesa 22.3.6 (LLVM 15.0.6)".into();
    a.device.driver_version = "0.0.1".into();
    let mut b = a.clone();
    b.index = 2;
    b.label = "mesa25".into();
    b.device.driver_info = "Mesa 25.0.7-2~bpo12+1 (LLVM 15.0.6)".into();
    let (ca, cb) = (caption(&a), caption(&b));
    assert_eq!(ca[0], "1 · lavapipe");
    assert_eq!(ca[1], cb[1], "the same device name");
    assert_eq!(ca[2], "Mesa 22.3.6 (LLVM 15.0.6) · llvmpipe 0.0.1");
    assert!(cb[2].contains("Mesa 25.0.7") && ca[2] != cb[2], "{cb:?}");
    let mut s = a.clone();
    s.device.driver_name = "SwiftShader driver".into();
    s.device.driver_info = String::new();
    s.device.driver_version = "5.0.0".into();
    assert_eq!(caption(&s)[2], "SwiftShader driver 5.0.0");
}
