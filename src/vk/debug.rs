//! The debug messenger: collects what the validation layer reports.
//!
//! Every message of warning or error severity is kept (with its message id) so that a run
//! can print them and exit 3, and a test can fail on them. Info and verbose messages are
//! loader chatter and are dropped, and so are a driver's notes of the out-of-memory results
//! it returns. The messenger exists only where the layer runs (`--validate`,
//! `SPECULA_VALIDATE=1`): a run without it prints nothing from the layer or the driver.

use ash::vk;
use std::ffi::CStr;
use std::sync::{Arc, Mutex};

/// One message from the validation layer (or the driver), warning or error.
#[derive(Clone, Debug)]
pub struct Message {
    pub severity: &'static str,
    pub id: String,
    pub text: String,
}

impl std::fmt::Display for Message {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "validation {}: [{}] {}",
            self.severity, self.id, self.text
        )
    }
}

/// Messages shared between the callback and the owner of the instance.
pub type MessageLog = Arc<Mutex<Vec<Message>>>;

/// Message ids we accept, each with the reason. Keep this list short.
const SUPPRESSED: &[(&str, &str)] = &[
    // The loader's notice that a layer or ICD manifest was found: information, not a fault.
    ("Loader Message", "loader chatter about manifests"),
];

/// Whether `m` is a driver's note of an out-of-memory result it returns (Mesa logs every
/// error it returns, as `[../src/gallium/frontends/lavapipe/lvp_device.c:1799]
/// VK_ERROR_OUT_OF_DEVICE_MEMORY`): not a finding of the layer. The caller sees the result
/// and says it in its own one line (`the scene does not fit in device memory`).
fn is_driver_result_note(m: &Message) -> bool {
    let source = m.id.rsplit_once(':').is_some_and(|(file, line)| {
        file.ends_with(".c") && !line.is_empty() && line.bytes().all(|b| b.is_ascii_digit())
    });
    let result = matches!(
        m.text.trim(),
        "VK_ERROR_OUT_OF_DEVICE_MEMORY" | "VK_ERROR_OUT_OF_HOST_MEMORY"
    );
    source && result
}

/// The messenger's callback.
///
/// # Safety
/// Called by the Vulkan loader with valid callback data and the `user_data` given at creation,
/// which must point at the `Mutex<Vec<Message>>` of a live [`MessageLog`].
pub unsafe extern "system" fn callback(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user: *mut std::ffi::c_void,
) -> vk::Bool32 {
    if user.is_null() || data.is_null() {
        return vk::FALSE;
    }
    let sev = if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR) {
        "error"
    } else if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::WARNING) {
        "warning"
    } else {
        return vk::FALSE;
    };
    let data = &*data;
    let text = |p: *const std::ffi::c_char| {
        if p.is_null() {
            String::new()
        } else {
            CStr::from_ptr(p).to_string_lossy().into_owned()
        }
    };
    let id = text(data.p_message_id_name);
    if SUPPRESSED.iter().any(|(s, _)| *s == id) {
        return vk::FALSE;
    }
    let msg = Message {
        severity: sev,
        id,
        text: text(data.p_message),
    };
    if is_driver_result_note(&msg) {
        return vk::FALSE;
    }
    eprintln!("{msg}");
    let log = &*(user as *const Mutex<Vec<Message>>);
    if let Ok(mut v) = log.lock() {
        v.push(msg);
    }
    vk::FALSE
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_a_drivers_out_of_memory_notes_are_dropped() {
        let m = |id: &str, text: &str| Message {
            severity: "error",
            id: id.into(),
            text: text.into(),
        };
        let lvp = "../src/gallium/frontends/lavapipe/lvp_device.c:1799";
        assert!(is_driver_result_note(&m(
            lvp,
            "VK_ERROR_OUT_OF_DEVICE_MEMORY"
        )));
        assert!(is_driver_result_note(&m(
            lvp,
            "VK_ERROR_OUT_OF_HOST_MEMORY"
        )));
        assert!(!is_driver_result_note(&m(lvp, "VK_ERROR_DEVICE_LOST")));
        assert!(!is_driver_result_note(&m(
            "VUID-vkAllocateMemory-pAllocateInfo-01713",
            "VK_ERROR_OUT_OF_DEVICE_MEMORY"
        )));
        assert!(!is_driver_result_note(&m(
            "SYNC-HAZARD-WRITE-AFTER-READ",
            "x"
        )));
    }
}
