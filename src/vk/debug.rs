//! The debug messenger: collects what the validation layer reports.
//!
//! Every message of warning or error severity is kept (with its message id) so that a run
//! can print them and exit 3, and a test can fail on them. Info and verbose messages are
//! loader chatter and are dropped.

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
    eprintln!("{msg}");
    let log = &*(user as *const Mutex<Vec<Message>>);
    if let Ok(mut v) = log.lock() {
        v.push(msg);
    }
    vk::FALSE
}
