//! An emulated DWM1001 passive listener (`uwb.md` §6-7): its shell wakes on two carriage returns, `lec`
//! toggles the continuous output, and every location update prints one `POS,idx,id,x,y,z,qf,1` line per tag,
//! with Gaussian position noise (the module's ±10 cm class of accuracy: σ = 5 cm per axis by default).

use super::uwb_listener_line;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rpl_core::Point;

/// The listener's state.
#[derive(Debug)]
pub struct Listener {
    line: Vec<u8>,
    carriage_returns: u8,
    shell: bool,
    printing: bool,
    noise: Normal<f32>,
    rng: ChaCha8Rng,
}

impl Listener {
    /// A listener whose positions have noise of standard deviation `sigma_m` per axis, drawn from `seed`.
    pub fn new(sigma_m: f32, seed: u64) -> Self {
        Listener {
            line: Vec::new(),
            carriage_returns: 0,
            shell: false,
            printing: false,
            noise: Normal::new(0.0, if sigma_m.is_finite() { sigma_m.max(0.0) } else { 0.0 })
                .expect("a finite, non-negative σ"),
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// Bytes from the host; returns the shell's output.
    pub fn receive(&mut self, bytes: &[u8]) -> Vec<u8> {
        let mut out = Vec::new();
        for &b in bytes {
            if !self.shell {
                // Generic (TLV) mode until two carriage returns within a second switch to the shell.
                if b == b'\r' {
                    self.carriage_returns += 1;
                    if self.carriage_returns == 2 {
                        self.shell = true;
                        out.extend_from_slice(b"DWM1001 TWR Real Time Location System\r\n\r\ndwm> ");
                    }
                }
                continue;
            }
            if b == b'\r' || b == b'\n' {
                let line = std::mem::take(&mut self.line);
                let cmd = String::from_utf8_lossy(&line).trim().to_string();
                if cmd.is_empty() {
                    out.extend_from_slice(b"\r\ndwm> ");
                    continue;
                }
                out.extend_from_slice(cmd.as_bytes());
                out.extend_from_slice(b"\r\n");
                match cmd.as_str() {
                    "lec" | "lep" => self.printing = !self.printing,
                    "quit" => {
                        self.shell = false;
                        self.carriage_returns = 0;
                        self.printing = false;
                        continue;
                    }
                    _ => out.extend_from_slice(b"unknown command\r\n"),
                }
                out.extend_from_slice(b"dwm> ");
            } else if self.line.len() < 64 {
                self.line.push(b);
            }
        }
        out
    }

    /// One location update: the tags' true positions (m, the anchors' frame) with noise, when printing.
    /// The noise is drawn whether or not the output is on, so a seed gives the same noise at the same update.
    pub fn update(&mut self, tags: &[(&str, Point)]) -> Vec<u8> {
        let mut out = Vec::new();
        for (i, (id, p)) in tags.iter().enumerate() {
            let (nx, ny) = (self.noise.sample(&mut self.rng), self.noise.sample(&mut self.rng));
            if self.printing {
                out.extend(uwb_listener_line(i as u8, id, p.x + nx, p.y + ny, 95));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::codec::Decoder;
    use crate::uwb::{ListenerDecoder, ShellLine};

    #[test]
    fn the_runtime_start_up_gives_tag_lines_with_bounded_noise() {
        let mut dwm = Listener::new(0.05, 7);
        assert!(
            dwm.update(&[("1A01", Point::new(1.0, 2.0))]).is_empty(),
            "silent before lec"
        );
        let banner = dwm.receive(b"\r\r");
        assert!(banner.ends_with(b"dwm> "));
        let echo = dwm.receive(b"lec\r");
        assert!(echo.starts_with(b"lec\r\n"));
        let mut decoder = ListenerDecoder::new();
        let mut tags = Vec::new();
        for _ in 0..200 {
            decoder.push(&dwm.update(&[("1A01", Point::new(1.0, 2.0)), ("2B02", Point::new(-3.0, 0.5))]));
            while let Some(line) = decoder.next() {
                if let Ok(ShellLine::Tag { id, position, .. }) = line {
                    tags.push((id, position));
                }
            }
        }
        assert_eq!(tags.len(), 400);
        let robot: Vec<_> = tags.iter().filter(|t| t.0 == "1A01").map(|t| t.1).collect();
        let mean_x = robot.iter().map(|p| p.x_mm as f64).sum::<f64>() / robot.len() as f64;
        assert!((mean_x - 1000.0).abs() < 15.0, "{mean_x}");
        assert!(robot.iter().all(|p| (p.y_mm - 2000).abs() < 300));
        assert!(robot.iter().any(|p| p.x_mm != 1000), "noisy");
        // Toggling lec stops the output.
        dwm.receive(b"lec\r");
        assert!(dwm.update(&[("1A01", Point::new(1.0, 2.0))]).is_empty());
    }
}
