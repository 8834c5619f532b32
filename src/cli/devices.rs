//! `specula devices`: the Vulkan devices, their drivers and versions (what `--device NAME`
//! chooses among).

use crate::vk::NoDevice;
use anyhow::Result;
use ash::vk;

/// One physical device as the driver reports it.
#[derive(Debug, serde::Serialize)]
pub struct DeviceInfo {
    pub index: usize,
    pub name: String,
    pub kind: String,
    /// `VkPhysicalDeviceDriverProperties`: the driver's name and info (Mesa's version).
    pub driver: String,
    /// `driverVersion`, decoded as Vulkan's version triple (vendors pack it differently).
    pub driver_version: String,
    pub api_version: String,
    pub vendor_id: u32,
    pub device_id: u32,
}

fn version(v: u32) -> String {
    format!(
        "{}.{}.{}",
        vk::api_version_major(v),
        vk::api_version_minor(v),
        vk::api_version_patch(v)
    )
}

fn c_str(s: Result<&std::ffi::CStr, std::ffi::FromBytesUntilNulError>) -> String {
    s.map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// Every physical device of every installed driver (an instance without layers).
pub fn list_devices() -> Result<Vec<DeviceInfo>> {
    let entry =
        unsafe { ash::Entry::load() }.map_err(|e| NoDevice(format!("no Vulkan loader ({e})")))?;
    let app = vk::ApplicationInfo::default().api_version(vk::API_VERSION_1_2);
    let info = vk::InstanceCreateInfo::default().application_info(&app);
    let instance = unsafe { entry.create_instance(&info, None) }
        .map_err(|e| NoDevice(format!("cannot create a Vulkan instance: {e}")))?;
    let physical = unsafe { instance.enumerate_physical_devices() }.unwrap_or_default();
    let list = physical
        .iter()
        .enumerate()
        .map(|(index, &p)| {
            let props = unsafe { instance.get_physical_device_properties(p) };
            let mut driver = vk::PhysicalDeviceDriverProperties::default();
            let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(&mut driver);
            unsafe { instance.get_physical_device_properties2(p, &mut props2) };
            let driver = format!(
                "{} {}",
                c_str(driver.driver_name_as_c_str()),
                c_str(driver.driver_info_as_c_str())
            );
            DeviceInfo {
                index,
                name: c_str(props.device_name_as_c_str()),
                kind: format!("{:?}", props.device_type).to_lowercase(),
                driver: driver.trim().to_string(),
                driver_version: version(props.driver_version),
                api_version: version(props.api_version),
                vendor_id: props.vendor_id,
                device_id: props.device_id,
            }
        })
        .collect();
    unsafe { instance.destroy_instance(None) };
    Ok(list)
}

pub fn devices(json: bool) -> Result<u8> {
    let list = list_devices()?;
    if list.is_empty() {
        return Err(NoDevice("no Vulkan device (is mesa-vulkan-drivers installed?)".into()).into());
    }
    for d in &list {
        if json {
            super::out(&serde_json::to_string(d)?)?;
        } else {
            super::out(&format!(
                "{}: {} ({}), driver {} (driverVersion {}), Vulkan {}, vendor 0x{:04x} device 0x{:04x}",
                d.index, d.name, d.kind, d.driver, d.driver_version, d.api_version, d.vendor_id, d.device_id
            ))?;
        }
    }
    Ok(0)
}
