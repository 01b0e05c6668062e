use std::ffi::OsString;
use std::path::PathBuf;

use crate::scene::{NormalMethod, Scene};

use super::*;

#[test]
fn pareto_marks_exactly_the_non_dominated_points() {
    let pts = [
        (1.0, 0.5),
        (2.0, 0.1),
        (2.0, 0.2), // same time as the second, worse
        (3.0, 0.1), // same error as the second, slower
        (4.0, 0.01),
        (0.5, 0.9),
        (4.0, 0.01), // duplicate of a front point
    ];
    assert_eq!(
        pareto_front(&pts),
        vec![true, true, false, false, true, true, true]
    );
    assert!(dominates((1.0, 1.0), (1.0, 2.0)));
    assert!(!dominates((1.0, 1.0), (1.0, 1.0)));
    assert!(!dominates((1.0, 3.0), (2.0, 2.0)));
}

#[test]
fn grid_and_one_at_a_time() {
    let scene = Scene::seed();
    let b = Config::of_scene(&scene);
    assert_eq!((b.max_steps, b.ao_samples), (256, 5));
    let sweep = Sweep {
        max_steps: vec![32, 256],
        relaxation: vec![1.0, 1.5],
        normals: vec![NormalMethod::Tetrahedron],
        ao_samples: vec![0, 5],
        grid: vec![SweepAxis::Steps, SweepAxis::Relaxation],
        ..Sweep::none()
    };
    let c = sweep.configurations(&b);
    // baseline (= steps 256, ω 1), 3 more grid points, tetrahedron, no AO.
    assert_eq!(c.len(), 6, "{c:#?}");
    assert_eq!(c[0], b);
    assert!(c.iter().any(|x| x.max_steps == 32 && x.relaxation == 1.5));
    assert!(
        c.iter()
            .any(|x| x.ao_samples == 0 && x.max_steps == 256 && x.relaxation == 1.0)
    );
    let labels: Vec<String> = c.iter().map(|x| x.label(&b)).collect();
    assert_eq!(labels[0], "baseline");
    assert!(
        labels.contains(&"steps 32, ω 1.5".to_string()),
        "{labels:?}"
    );
    assert!(labels.contains(&"no AO".to_string()), "{labels:?}");
    // Applied settings land in the scene; AO keeps the scene's spacing and strength.
    let s = c[1].apply(&scene);
    assert_eq!(s.settings.max_steps, c[1].max_steps);
    let ao3 = Config {
        ao_samples: 3,
        ..b.clone()
    }
    .apply(&scene);
    let ao = ao3.settings.ao.unwrap();
    assert_eq!((ao.samples, ao.spacing, ao.strength), (3, 0.1, 3.0));
    assert!(
        Config { ao_samples: 0, ..b }
            .apply(&scene)
            .settings
            .ao
            .is_none()
    );
}

#[test]
fn a_budget_study_varies_workgroups_and_tiles_on_the_scene_own_settings() {
    let scene = Scene::seed();
    let b = Config::of_scene(&scene);
    let sweep = BudgetSweep {
        max_steps: vec![64],
        hit_epsilon: vec![1e-3],
        relaxation: vec![1.0],
        workgroups: vec![[8, 8], [16, 8]],
        tiles: vec![[256, 256], [128, 64]],
        one_at_a_time: false,
    };
    let c = sweep.candidates(&b, &scene);
    // baseline, steps 64 eps 1e-3, workgroup 16x8, tile 128x64.
    assert_eq!(c.len(), 4, "{c:#?}");
    assert_eq!((c[0].workgroup, c[0].tile), ([8, 8], [256, 256]));
    let tiled = c
        .iter()
        .find(|x| x.tile == [128, 64])
        .expect("a tile candidate");
    assert_eq!((&tiled.config, tiled.workgroup), (&b, [8, 8]));
    assert_eq!(super::budget::candidate_settings(tiled).tile, [128, 64]);
    let wide = c
        .iter()
        .find(|x| x.workgroup == [16, 8])
        .expect("a workgroup candidate");
    assert_eq!((&wide.config, wide.tile), (&b, [256, 256]));
    assert_eq!(
        crate::render::VulkanSettings::default().tile,
        super::budget::DEFAULT_TILE,
        "the study's default tile is the renderer's"
    );
}

#[test]
fn sweep_validation_names_the_parameter() {
    let bad = Sweep {
        relaxation: vec![2.0],
        ..Sweep::none()
    };
    assert!(
        bad.validate()
            .unwrap_err()
            .to_string()
            .starts_with("--relaxation")
    );
    let bad = Sweep {
        max_steps: vec![0],
        ..Sweep::none()
    };
    assert!(
        bad.validate()
            .unwrap_err()
            .to_string()
            .starts_with("--steps")
    );
    assert!(Sweep::default().validate().is_ok());
}

#[test]
fn cache_dir_rule() {
    let env = |pairs: &'static [(&'static str, &'static str)]| {
        move |k: &str| {
            pairs
                .iter()
                .find(|(n, _)| *n == k)
                .map(|(_, v)| OsString::from(v))
        }
    };
    const ALL: &[(&str, &str)] = &[
        ("SDFMARCH_CACHE_DIR", "/o"),
        ("XDG_CACHE_HOME", "/x"),
        ("HOME", "/h"),
    ];
    assert_eq!(cache_dir_from(env(ALL)), Some(PathBuf::from("/o")));
    assert_eq!(
        cache_dir_from(env(&[("SDFMARCH_CACHE_DIR", ""), ("XDG_CACHE_HOME", "/x")])),
        Some(PathBuf::from("/x/sdfmarch"))
    );
    assert_eq!(
        cache_dir_from(env(&[("XDG_CACHE_HOME", "rel"), ("HOME", "/h")])),
        Some(PathBuf::from("/h/.cache/sdfmarch"))
    );
    assert_eq!(cache_dir_from(env(&[])), None);
}

#[test]
fn cache_key_follows_scene_size_and_settings() {
    let s = Scene::seed();
    let r = ReferenceSettings::default();
    let k = r.cache_key(&s, 40, 30);
    assert_ne!(k, r.cache_key(&s, 30, 40));
    let more = ReferenceSettings {
        max_steps: r.max_steps * 2,
        ..r.clone()
    };
    assert_ne!(k, more.cache_key(&s, 40, 30));
    let mut s2 = s.clone();
    s2.exposure += 0.1;
    assert_ne!(k, r.cache_key(&s2, 40, 30));
    assert_eq!(k, r.cache_key(&Scene::seed(), 40, 30));
}
