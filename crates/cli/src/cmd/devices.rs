//! `simucap devices`: list serial ports and HID devices.
use anyhow::Result;
use serde_json::json;

/// List serial ports and USB HID devices.
#[derive(clap::Args, Debug)]
#[command(after_help = "Example:\n  simucap devices\n  simucap devices --json")]
pub struct Args {
    /// One JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs the command.
pub fn run(args: Args) -> Result<()> {
    #[cfg(unix)]
    let ports = simucap_transport::serial::list_ports()?;
    #[cfg(not(unix))]
    let ports: Vec<simucap_transport::serial::PortInfo> = Vec::new();
    // HID enumeration can fail where /sys or hidraw is missing: report it, keep the serial list.
    let hid = simucap_transport::hid::list_devices();
    if args.json {
        let hid_json = match &hid {
            Ok(list) => json!(list
                .iter()
                .map(|d| json!({"vid": format!("{:04x}", d.vid), "pid": format!("{:04x}", d.pid), "description": d.description}))
                .collect::<Vec<_>>()),
            Err(e) => json!({"error": e.to_string()}),
        };
        let serial: Vec<_> = ports
            .iter()
            .map(|p| json!({"path": p.path, "description": p.description}))
            .collect();
        println!("{}", json!({"serial": serial, "hid": hid_json}));
        return Ok(());
    }
    println!("Serial ports:");
    if ports.is_empty() {
        println!("  (none; pseudo-terminals such as `simucap simulate --pty` are not listed)");
    }
    for p in &ports {
        println!("  {:<20} {}", p.path, p.description);
    }
    println!("HID devices:");
    match hid {
        Ok(list) if list.is_empty() => println!("  (none)"),
        Ok(list) => {
            for d in list {
                println!("  {:04x}:{:04x}            {}", d.vid, d.pid, d.description);
            }
        }
        Err(e) => println!("  (cannot list: {e})"),
    }
    Ok(())
}
