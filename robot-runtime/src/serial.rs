//! Serial ports: opening them with clear errors, and a reader thread per port that timestamps what arrives.

use crate::control::Port;
use std::io::Read;
use std::sync::mpsc::Sender;
use std::time::{Duration, Instant};

/// What a reader thread reports.
pub enum Event {
    Bytes { port: Port, t_ns: u64, bytes: Vec<u8> },
    Lost { port: Port, error: String },
}

/// Opens `path` at `baud` (8N1, no flow control), or says why not (missing, busy, no permission).
pub fn open(path: &str, baud: u32) -> Result<Box<dyn serialport::SerialPort>, String> {
    serialport::new(path, baud)
        .data_bits(serialport::DataBits::Eight)
        .parity(serialport::Parity::None)
        .stop_bits(serialport::StopBits::One)
        .flow_control(serialport::FlowControl::None)
        .timeout(Duration::from_millis(20))
        .open()
        .map_err(|e| match e.kind() {
            serialport::ErrorKind::NoDevice => format!("{path}: no such device (is it plugged in?)"),
            serialport::ErrorKind::Io(std::io::ErrorKind::NotFound) => {
                format!("{path}: no such port (is it plugged in?)")
            }
            serialport::ErrorKind::Io(std::io::ErrorKind::PermissionDenied) => {
                format!("{path}: permission denied (is the user in the dialout group?)")
            }
            _ => format!("{path}: cannot open ({e}; is another program using it?)"),
        })
}

/// Reads `port` until it fails, sending each chunk with its receive time since `start`.
pub fn spawn_reader(mut reader: Box<dyn serialport::SerialPort>, port: Port, start: Instant, out: Sender<Event>) {
    std::thread::spawn(move || {
        let mut buf = [0u8; 4096];
        loop {
            match reader.read(&mut buf) {
                Ok(0) => {
                    let _ = out.send(Event::Lost {
                        port,
                        error: "end of stream".into(),
                    });
                    return;
                }
                Ok(n) => {
                    let t_ns = start.elapsed().as_nanos() as u64;
                    if out
                        .send(Event::Bytes {
                            port,
                            t_ns,
                            bytes: buf[..n].to_vec(),
                        })
                        .is_err()
                    {
                        return;
                    }
                }
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut || e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => {
                    let _ = out.send(Event::Lost {
                        port,
                        error: e.to_string(),
                    });
                    return;
                }
            }
        }
    });
}
