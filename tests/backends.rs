//! The backend suite (`tests/backend_suite`) stamped out once per backend: the CPU reference
//! and the system's Vulkan device, one test per case and backend (`tests/drivers.rs` runs the
//! same cases on every other installed driver).

use sdfmarch::render::{CpuReference, RenderBackend, VulkanRenderer};

mod backend_suite;
mod common;

/// Runs the suite's case `name` on the CPU reference.
fn cpu_reference(name: &str) {
    run(&CpuReference, name);
}

/// Runs the suite's case `name` on the system's Vulkan device, opened for it (under the
/// validation layer when the suite runs under it) and torn down after it, which must be clean.
fn vulkan(name: &str) {
    let r: VulkanRenderer = common::renderer();
    run(&r, name);
    let report = sdfmarch::render::teardown(r.into_context());
    assert!(report.is_clean(), "teardown after {name}: {report}");
}

/// Runs the suite's case `name` on `backend`, panicking with what it found.
fn run(backend: &dyn RenderBackend, name: &str) {
    let (_, case) = backend_suite::CASES
        .iter()
        .find(|(n, _)| *n == name)
        .unwrap_or_else(|| panic!("no case {name} in the backend suite"));
    match case(backend) {
        Ok(note) => println!("{name} on {}: {note}", backend.device_name()),
        Err(e) => panic!("{name} on {}: {e}", backend.device_name()),
    }
}

/// One module per backend, one test per case of the suite.
macro_rules! backend_suite {
    ($backend:ident, $make:expr) => {
        mod $backend {
            backend_suite!(@cases $make;
                awkward_sizes_render_whole_frames,
                the_aovs_agree_with_each_other,
                the_centre_ray_is_the_same_pixel_at_any_odd_size,
                a_view_of_nothing_draws_only_the_background,
                a_render_repeats_itself_bit_for_bit,
                a_scene_no_file_could_hold_is_refused_by_its_node_path);
        }
    };
    (@cases $make:expr; $($case:ident),*) => {
        $(
            #[test]
            fn $case() {
                $make(stringify!($case));
            }
        )*
    };
}

backend_suite!(cpu_reference, super::cpu_reference);
backend_suite!(vulkan, super::vulkan);

/// Every case of the suite is stamped out above (a new case without a test fails here).
#[test]
fn every_case_is_stamped_out() {
    let stamped = [
        "awkward_sizes_render_whole_frames",
        "the_aovs_agree_with_each_other",
        "the_centre_ray_is_the_same_pixel_at_any_odd_size",
        "a_view_of_nothing_draws_only_the_background",
        "a_render_repeats_itself_bit_for_bit",
        "a_scene_no_file_could_hold_is_refused_by_its_node_path",
    ];
    let cases: Vec<&str> = backend_suite::CASES.iter().map(|(n, _)| *n).collect();
    assert_eq!(
        cases, stamped,
        "the suite's cases and the tests stamped out for them"
    );
}
