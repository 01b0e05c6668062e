//! Vulkan entry and instance, the optional validation layer and the `VK_EXT_debug_utils`
//! messenger that records every message it sees.

use std::ffi::{CStr, c_char, c_void};
use std::sync::{Arc, Mutex};

use ash::vk;
use serde::Serialize;

use super::error::{GpuError, Result, VkContext};
use super::tracking::{LiveObjects, ObjectKind};

/// Name of the Khronos validation layer.
pub const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// Severity of a debug-utils message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub enum Severity {
    /// Diagnostic chatter (loader, layer).
    Verbose,
    /// Informational.
    Info,
    /// A likely mistake or a performance problem.
    Warning,
    /// A violation of the Vulkan specification.
    Error,
}

impl Severity {
    fn from_flags(f: vk::DebugUtilsMessageSeverityFlagsEXT) -> Severity {
        if f.contains(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR) {
            Severity::Error
        } else if f.contains(vk::DebugUtilsMessageSeverityFlagsEXT::WARNING) {
            Severity::Warning
        } else if f.contains(vk::DebugUtilsMessageSeverityFlagsEXT::INFO) {
            Severity::Info
        } else {
            Severity::Verbose
        }
    }
}

/// One message of the validation layer (or the loader) through `VK_EXT_debug_utils`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ValidationMessage {
    /// Severity.
    pub severity: Severity,
    /// Message types, e.g. `validation`, `general|performance`.
    pub types: String,
    /// Message id name, e.g. `VUID-vkCmdDispatch-None-02691` (empty when the layer gave none).
    pub id_name: String,
    /// Message id number.
    pub id_number: i32,
    /// The message text.
    pub text: String,
}

impl std::fmt::Display for ValidationMessage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "[{:?} {}] {}: {}",
            self.severity, self.types, self.id_name, self.text
        )
    }
}

/// The store of validation messages. Cloning gives another handle to the same store, which
/// outlives the context (messages at device and messenger teardown are still recorded).
#[derive(Clone, Default)]
pub struct ValidationLog(
    Arc<Mutex<Vec<ValidationMessage>>>,
    Arc<std::sync::atomic::AtomicBool>,
);

/// Environment variable naming a file that every validated instance appends its summary to when
/// it is destroyed (see [`ValidationLog::append_summary`]): `scripts/test.sh` sets it so the
/// whole test suite can be checked for validation warnings and errors at its end.
pub const SUITE_LOG_ENV: &str = "SDFMARCH_VALIDATION_LOG";

impl std::fmt::Debug for ValidationLog {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.messages()).finish()
    }
}

impl ValidationLog {
    /// Every message recorded so far, all severities.
    pub fn messages(&self) -> Vec<ValidationMessage> {
        self.0.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }

    /// The messages of warning or error severity.
    pub fn problems(&self) -> Vec<ValidationMessage> {
        self.messages()
            .into_iter()
            .filter(|m| m.severity >= Severity::Warning)
            .collect()
    }

    /// Marks the warnings and errors of this log as provoked on purpose (a test of the layer
    /// itself, such as a deliberate leak): [`ValidationLog::append_summary`] counts them apart.
    pub fn expect_problems(&self) {
        self.1.store(true, std::sync::atomic::Ordering::Relaxed);
    }

    /// The summary a validated instance leaves in the suite log: a line
    /// `instance pid=P messages=M problems=K expected=E`, then one `problem: ...` line per
    /// warning or error that was not expected.
    pub fn summary(&self) -> String {
        let all = self.messages();
        let problems = self.problems();
        let expected = self.1.load(std::sync::atomic::Ordering::Relaxed);
        let (shown, hidden) = if expected {
            (Vec::new(), problems.len())
        } else {
            (problems, 0)
        };
        let mut out = format!(
            "instance pid={} messages={} problems={} expected={hidden}\n",
            std::process::id(),
            all.len(),
            shown.len()
        );
        for m in shown {
            out.push_str(&format!("problem: {}\n", m.to_string().replace('\n', " ")));
        }
        out
    }

    /// Appends [`ValidationLog::summary`] to the file named by [`SUITE_LOG_ENV`], when set (one
    /// write in append mode, so processes and threads do not interleave their lines).
    pub fn append_summary(&self) {
        let Some(path) = std::env::var_os(SUITE_LOG_ENV).filter(|p| !p.is_empty()) else {
            return;
        };
        use std::io::Write as _;
        if let Ok(mut f) = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
        {
            let _ = f.write_all(self.summary().as_bytes());
        }
    }

    /// The create info of a debug-utils messenger that records every message (all severities
    /// and types) into this log: for an instance of the caller's, such as that of an
    /// [`super::ExternalDevice`]. The log (this handle or a clone) must outlive the messenger,
    /// whose user data points into it.
    pub fn messenger_info(&self) -> vk::DebugUtilsMessengerCreateInfoEXT<'static> {
        messenger_info(self)
    }

    /// The pointer handed to the messenger as user data (the mutex inside the `Arc`).
    pub(crate) fn user_data(&self) -> *mut c_void {
        Arc::as_ptr(&self.0) as *mut c_void
    }
}

/// The debug-utils callback: records every message into the [`ValidationLog`] behind
/// `user_data`. Never panics (it is called from the driver, across an FFI boundary).
unsafe extern "system" fn debug_callback(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user_data: *mut c_void,
) -> vk::Bool32 {
    if user_data.is_null() || data.is_null() {
        return vk::FALSE;
    }
    // SAFETY: `user_data` is `Arc::as_ptr` of the log's mutex, kept alive by the
    // `InstanceShared` (or the caller who made the messenger) until after the messenger and
    // the instance are destroyed; `data` is valid for the duration of the call (Vulkan spec).
    let (log, data) = unsafe {
        (
            &*(user_data as *const Mutex<Vec<ValidationMessage>>),
            &*data,
        )
    };
    let text = |p: *const c_char| {
        if p.is_null() {
            String::new()
        } else {
            // SAFETY: non-null strings of the callback data are NUL-terminated (Vulkan spec)
            // and live for the duration of the call.
            unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
        }
    };
    let mut kinds = Vec::new();
    if types.contains(vk::DebugUtilsMessageTypeFlagsEXT::GENERAL) {
        kinds.push("general");
    }
    if types.contains(vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION) {
        kinds.push("validation");
    }
    if types.contains(vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE) {
        kinds.push("performance");
    }
    let message = ValidationMessage {
        severity: Severity::from_flags(severity),
        types: kinds.join("|"),
        id_name: text(data.p_message_id_name),
        id_number: data.message_id_number,
        text: text(data.p_message),
    };
    log.lock().unwrap_or_else(|e| e.into_inner()).push(message);
    vk::FALSE
}

/// Create info of a messenger that records every message (all severities, all types) into
/// `log`. The log must outlive the messenger.
pub(crate) fn messenger_info(log: &ValidationLog) -> vk::DebugUtilsMessengerCreateInfoEXT<'static> {
    vk::DebugUtilsMessengerCreateInfoEXT::default()
        .message_severity(
            vk::DebugUtilsMessageSeverityFlagsEXT::VERBOSE
                | vk::DebugUtilsMessageSeverityFlagsEXT::INFO
                | vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
                | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR,
        )
        .message_type(
            vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
        )
        .pfn_user_callback(Some(debug_callback))
        .user_data(log.user_data())
}

/// Loads the Vulkan loader.
pub(crate) fn load_entry() -> Result<ash::Entry> {
    // SAFETY: loading the system Vulkan loader runs its initialisation code; it is the
    // library every Vulkan application loads, and we keep the `Entry` (and so the library)
    // alive for as long as any object made from it.
    unsafe { ash::Entry::load() }.map_err(|e| GpuError::LoaderMissing(e.to_string()))
}

/// The instance API version the context asks for: the loader's version, capped at 1.3,
/// at least 1.1.
pub(crate) fn instance_api_version(entry: &ash::Entry) -> Result<u32> {
    // SAFETY: a global command of a loaded entry, no preconditions.
    let version = unsafe { entry.try_enumerate_instance_version() }
        .vk("vkEnumerateInstanceVersion")?
        .unwrap_or(vk::API_VERSION_1_0);
    let (major, minor) = (
        vk::api_version_major(version),
        vk::api_version_minor(version),
    );
    if major == 1 && minor < 1 {
        return Err(GpuError::ApiTooOld(format!("{major}.{minor}")));
    }
    Ok(if major > 1 || minor >= 3 {
        vk::API_VERSION_1_3
    } else {
        vk::make_api_version(0, 1, minor, 0)
    })
}

fn has_extension(list: &[vk::ExtensionProperties], name: &CStr) -> bool {
    list.iter()
        .any(|e| e.extension_name_as_c_str().is_ok_and(|n| n == name))
}

/// The instance, shared by the device and everything made from it. Destroys the messenger,
/// then the instance, when the last user is gone (only what it created).
pub(crate) struct InstanceShared {
    /// The loader. Kept alive as long as the instance.
    pub entry: ash::Entry,
    /// The instance.
    pub raw: ash::Instance,
    messenger: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    /// The message store; its mutex is the messenger's user data, so it is dropped only after
    /// the messenger and the instance are destroyed.
    pub log: ValidationLog,
    owned: bool,
    live: LiveObjects,
}

impl InstanceShared {
    /// Loads Vulkan and creates an instance, with the validation layer and a recording
    /// messenger when `validation` is set.
    pub fn create(validation: bool, live: &LiveObjects) -> Result<InstanceShared> {
        let entry = load_entry()?;
        let api_version = instance_api_version(&entry)?;
        // SAFETY: global commands of a loaded entry, no preconditions.
        let (extensions, layers) = unsafe {
            (
                entry
                    .enumerate_instance_extension_properties(None)
                    .vk("vkEnumerateInstanceExtensionProperties")?,
                entry
                    .enumerate_instance_layer_properties()
                    .vk("vkEnumerateInstanceLayerProperties")?,
            )
        };
        let mut ext_names: Vec<*const c_char> = Vec::new();
        let mut layer_names: Vec<*const c_char> = Vec::new();
        let mut flags = vk::InstanceCreateFlags::empty();
        let mut sync_validation = false;
        if has_extension(&extensions, ash::khr::portability_enumeration::NAME) {
            ext_names.push(ash::khr::portability_enumeration::NAME.as_ptr());
            flags |= vk::InstanceCreateFlags::ENUMERATE_PORTABILITY_KHR;
        }
        if validation {
            if !layers
                .iter()
                .any(|l| l.layer_name_as_c_str().is_ok_and(|n| n == VALIDATION_LAYER))
            {
                return Err(GpuError::ValidationUnavailable(
                    "the layer VK_LAYER_KHRONOS_validation".into(),
                ));
            }
            // SAFETY: as above; the layer name is a valid NUL-terminated string.
            let layer_exts = unsafe {
                entry
                    .enumerate_instance_extension_properties(Some(VALIDATION_LAYER))
                    .vk("vkEnumerateInstanceExtensionProperties")?
            };
            if !has_extension(&extensions, ash::ext::debug_utils::NAME)
                && !has_extension(&layer_exts, ash::ext::debug_utils::NAME)
            {
                return Err(GpuError::ValidationUnavailable(
                    "the instance extension VK_EXT_debug_utils".into(),
                ));
            }
            layer_names.push(VALIDATION_LAYER.as_ptr());
            ext_names.push(ash::ext::debug_utils::NAME.as_ptr());
            if has_extension(&layer_exts, ash::ext::validation_features::NAME) {
                ext_names.push(ash::ext::validation_features::NAME.as_ptr());
                sync_validation = true;
            }
        }
        let log = ValidationLog::default();
        let app = vk::ApplicationInfo::default()
            .application_name(c"sdfmarch")
            .application_version(1)
            .engine_name(c"sdfmarch")
            .engine_version(1)
            .api_version(api_version);
        // Chained into the create info, this messenger also records messages of
        // vkCreateInstance and vkDestroyInstance.
        let mut chained = messenger_info(&log);
        let mut info = vk::InstanceCreateInfo::default()
            .flags(flags)
            .application_info(&app)
            .enabled_layer_names(&layer_names)
            .enabled_extension_names(&ext_names);
        // Synchronization validation checks the barriers and fences of the dispatcher too.
        let enables = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
        let mut features =
            vk::ValidationFeaturesEXT::default().enabled_validation_features(&enables);
        if validation {
            info = info.push_next(&mut chained);
        }
        if sync_validation {
            info = info.push_next(&mut features);
        }
        // SAFETY: the create info and everything it points to (names, app info, chained
        // messenger info whose user data `log` we keep until after vkDestroyInstance) are alive
        // for the call; the extensions and layers were checked to exist.
        let raw = unsafe { entry.create_instance(&info, None) }
            .map_err(super::error::create_instance_error)?;
        live.add(ObjectKind::Instance);
        let mut shared = InstanceShared {
            entry,
            raw,
            messenger: None,
            log,
            owned: true,
            live: live.clone(),
        };
        if validation {
            let loader = ash::ext::debug_utils::Instance::new(&shared.entry, &shared.raw);
            let info = messenger_info(&shared.log);
            // SAFETY: the instance was created with VK_EXT_debug_utils enabled; the user data
            // (the log) outlives the messenger, which is destroyed in `Drop` before the instance.
            let messenger = unsafe { loader.create_debug_utils_messenger(&info, None) }
                .vk("vkCreateDebugUtilsMessengerEXT")?;
            live.add(ObjectKind::DebugMessenger);
            shared.messenger = Some((loader, messenger));
        }
        Ok(shared)
    }

    /// Wraps an instance the caller owns: nothing is destroyed on drop and no messenger is
    /// installed (the caller decides about validation).
    pub fn external(entry: ash::Entry, raw: ash::Instance, live: &LiveObjects) -> InstanceShared {
        InstanceShared {
            entry,
            raw,
            messenger: None,
            log: ValidationLog::default(),
            owned: false,
            live: live.clone(),
        }
    }
}

impl Drop for InstanceShared {
    fn drop(&mut self) {
        let validated = self.messenger.is_some();
        if let Some((loader, messenger)) = self.messenger.take() {
            // SAFETY: the messenger was created from this instance and is destroyed once; it
            // is the last object of the instance to go, so device teardown messages were seen.
            unsafe { loader.destroy_debug_utils_messenger(messenger, None) };
            self.live.sub(ObjectKind::DebugMessenger);
        }
        if self.owned {
            // SAFETY: the instance was created by `create`; every child object (device,
            // messenger) holds an `Arc` to this struct and is therefore already destroyed.
            unsafe { self.raw.destroy_instance(None) };
            self.live.sub(ObjectKind::Instance);
        }
        if validated {
            self.log.append_summary();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn push(log: &ValidationLog, severity: Severity, text: &str) {
        log.0.lock().unwrap().push(ValidationMessage {
            severity,
            types: "validation".into(),
            id_name: "VUID-test".into(),
            id_number: 1,
            text: text.into(),
        });
    }

    #[test]
    fn the_suite_summary_lists_problems_unless_they_were_provoked() {
        let log = ValidationLog::default();
        push(&log, Severity::Info, "layer loaded");
        assert!(log.summary().contains("messages=1 problems=0 expected=0"));
        push(&log, Severity::Warning, "a\nwarning");
        push(&log, Severity::Error, "an error");
        let s = log.summary();
        assert!(s.contains("messages=3 problems=2 expected=0"), "{s}");
        assert_eq!(
            s.lines().filter(|l| l.starts_with("problem: ")).count(),
            2,
            "{s}"
        );
        assert!(s.contains("a warning"), "one line per problem: {s}");
        log.clone().expect_problems();
        let s = log.summary();
        assert!(s.contains("problems=0 expected=2"), "{s}");
        assert!(!s.contains("problem: "), "{s}");
    }
}
