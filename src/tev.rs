//! `render --tev HOST:PORT` and `view --tev HOST:PORT`: the image sent to a display server
//! that speaks tev's TCP protocol (tev itself; HDRView too) as it refines, so a render on a
//! headless machine is watched from another.
//!
//! The protocol: each packet is its length in bytes as a little-endian u32 (the four bytes
//! included), a type byte, then its fields, little-endian, each string followed by a NUL and
//! each bool one byte. specula sends two kinds:
//! - CreateImage (4): grab focus, name, width, height (i32), channel count (i32), the
//!   channels' names: once, and again whenever the size changes (tev replaces an image of
//!   the same name);
//! - UpdateImage version 3 (6): grab focus, name, channel count, the channels' names, the
//!   tile's x, y, width, height (i32), each channel's offset and stride (i64, in floats) into
//!   the data, then the data (f32): the image as RGBA floats, interleaved (offsets 0 1 2 3,
//!   stride 4), in bands of rows so no packet is over [`MAX_PACKET_BYTES`].
//!
//! A server that is not there is refused before anything renders (one line naming `--tev`,
//! exit 2); one that goes away while the image refines is said once, and the render goes on.

use crate::image_io::Rgba32f;
use crate::InputError;
use anyhow::Result;
use std::io::Write as _;
use std::net::{TcpStream, ToSocketAddrs};
use std::time::Duration;

/// The packet types specula sends (tev's numbering).
pub const CREATE_IMAGE: u8 = 4;
pub const UPDATE_IMAGE_V3: u8 = 6;
/// The most bytes one update packet holds (a band of rows of the image).
pub const MAX_PACKET_BYTES: usize = 4 << 20;
/// The channels sent, in the order of the interleaved data.
pub const CHANNELS: [&str; 4] = ["R", "G", "B", "A"];
/// How long a connection, or a write the server does not take, may wait.
const TIMEOUT: Duration = Duration::from_secs(10);

/// A connection to a display server, or what is left of one that went away.
pub struct Tev {
    addr: String,
    stream: Option<TcpStream>,
    /// The image the server last created: its name and size.
    created: Option<(String, u32, u32)>,
}

/// A packet under construction: its length (filled in by [`Packet::finish`]) and type.
struct Packet(Vec<u8>);

impl Packet {
    fn new(kind: u8, capacity: usize) -> Packet {
        let mut v = Vec::with_capacity(capacity + 64);
        v.extend_from_slice(&[0, 0, 0, 0, kind]);
        Packet(v)
    }
    fn bool(&mut self, b: bool) {
        self.0.push(u8::from(b));
    }
    fn str(&mut self, s: &str) {
        // A NUL ends a string: none inside one (the name is the scene's file name).
        self.0.extend(s.bytes().filter(|&b| b != 0));
        self.0.push(0);
    }
    fn i32(&mut self, v: i32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn i64(&mut self, v: i64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn finish(mut self) -> Vec<u8> {
        let n = self.0.len() as u32;
        self.0[..4].copy_from_slice(&n.to_le_bytes());
        self.0
    }
}

/// The CreateImage packet of an image `name` of `width` x `height`, RGBA.
pub fn create_packet(name: &str, width: u32, height: u32) -> Vec<u8> {
    let mut p = Packet::new(CREATE_IMAGE, 64);
    p.bool(true);
    p.str(name);
    p.i32(width as i32);
    p.i32(height as i32);
    p.i32(CHANNELS.len() as i32);
    for c in CHANNELS {
        p.str(c);
    }
    p.finish()
}

/// The UpdateImage (version 3) packets of `img`: a band of whole rows each.
pub fn update_packets<'a>(name: &str, img: &'a Rgba32f) -> impl Iterator<Item = Vec<u8>> + 'a {
    let name = name.to_string();
    let row_bytes = img.width.max(1) as usize * 16;
    let rows = (MAX_PACKET_BYTES / row_bytes).max(1) as u32;
    (0..img.height).step_by(rows as usize).map(move |y| {
        let h = rows.min(img.height - y);
        let w = img.width as usize;
        let band = &img.pixels[y as usize * w..(y + h) as usize * w];
        let mut p = Packet::new(UPDATE_IMAGE_V3, band.len() * 16);
        p.bool(false);
        p.str(&name);
        p.i32(CHANNELS.len() as i32);
        for c in CHANNELS {
            p.str(c);
        }
        p.i32(0);
        p.i32(y as i32);
        p.i32(img.width as i32);
        p.i32(h as i32);
        for c in 0..CHANNELS.len() {
            p.i64(c as i64);
        }
        for _ in 0..CHANNELS.len() {
            p.i64(CHANNELS.len() as i64);
        }
        for px in band {
            for v in px {
                p.0.extend_from_slice(&v.to_le_bytes());
            }
        }
        p.finish()
    })
}

impl Tev {
    /// Connect to the server at `addr` (`HOST:PORT`); a server that is not there (or an
    /// address that is not one) is one line naming `--tev`, exit 2.
    pub fn connect(addr: &str) -> Result<Tev> {
        let bad = |why: String| InputError(format!("--tev {addr}: {why}"));
        let addrs: Vec<_> = addr
            .to_socket_addrs()
            .map_err(|e| bad(format!("not a HOST:PORT address ({e})")))?
            .collect();
        let mut last = None;
        for a in &addrs {
            match TcpStream::connect_timeout(a, TIMEOUT) {
                Ok(stream) => {
                    stream
                        .set_write_timeout(Some(TIMEOUT))
                        .map_err(|e| bad(e.to_string()))?;
                    let _ = stream.set_nodelay(true);
                    return Ok(Tev {
                        addr: addr.to_string(),
                        stream: Some(stream),
                        created: None,
                    });
                }
                Err(e) => last = Some(e),
            }
        }
        Err(bad(match last {
            Some(e) => format!("no display server there ({e}): start tev (or another server of its protocol) first"),
            None => "the name has no address".into(),
        })
        .into())
    }

    /// Whether the server is still there.
    pub fn connected(&self) -> bool {
        self.stream.is_some()
    }

    /// Send `img` as the image `name` (created first, or again at a new size). A server gone
    /// is said once on standard error; the caller goes on without it.
    pub fn show(&mut self, name: &str, img: &Rgba32f) {
        if self.stream.is_none() {
            return;
        }
        let created = Some((name.to_string(), img.width, img.height));
        let mut sent = Ok(());
        if self.created != created {
            sent = self.send(&create_packet(name, img.width, img.height));
            if sent.is_ok() {
                self.created = created;
            }
        }
        if sent.is_ok() {
            for p in update_packets(name, img) {
                sent = self.send(&p);
                if sent.is_err() {
                    break;
                }
            }
        }
        if let Err(e) = sent {
            eprintln!(
                "specula: --tev {}: the display server went away ({e}); going on without it",
                self.addr
            );
            self.stream = None;
        }
    }

    fn send(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        let s = self.stream.as_mut().expect("connected");
        s.write_all(bytes)?;
        s.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn packets_are_laid_out_as_tev_reads_them() {
        let c = create_packet("a", 3, 2);
        assert_eq!(
            u32::from_le_bytes(c[..4].try_into().unwrap()) as usize,
            c.len()
        );
        assert_eq!(&c[4..8], &[CREATE_IMAGE, 1, b'a', 0]);
        assert_eq!(i32::from_le_bytes(c[8..12].try_into().unwrap()), 3);
        assert_eq!(&c[c.len() - 8..], b"R\0G\0B\0A\0");
        let img = Rgba32f {
            width: 3,
            height: 2,
            pixels: (0..6).map(|i| [i as f32, 0.5, -1.0, 1.0]).collect(),
        };
        let u: Vec<Vec<u8>> = update_packets("a", &img).collect();
        assert_eq!(u.len(), 1);
        let p = &u[0];
        assert_eq!(
            u32::from_le_bytes(p[..4].try_into().unwrap()) as usize,
            p.len()
        );
        // type, focus, "a\0", 4 channels, "R\0G\0B\0A\0", x y w h, 4 offsets, 4 strides, data
        let header = 4 + 1 + 1 + 2 + 4 + 8 + 16 + 32 + 32;
        assert_eq!(p.len(), header + 6 * 16);
        let f = |at: usize| f32::from_le_bytes(p[at..at + 4].try_into().unwrap());
        assert_eq!(f(header + 16 * 5), 5.0);
        assert_eq!(f(header + 16 * 5 + 8), -1.0);
    }

    #[test]
    fn a_large_image_goes_in_bands_of_whole_rows() {
        let img = Rgba32f {
            width: 4096,
            height: 200,
            pixels: vec![[0.0; 4]; 4096 * 200],
        };
        let bands: Vec<Vec<u8>> = update_packets("x", &img).collect();
        let rows = MAX_PACKET_BYTES / (4096 * 16);
        assert_eq!(bands.len(), 200_usize.div_ceil(rows));
        assert!(bands.iter().all(|b| b.len() <= MAX_PACKET_BYTES + 256));
    }

    #[test]
    fn no_server_is_one_line_naming_the_flag() {
        // A port just bound and closed again: nothing listens there.
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let e = Tev::connect(&format!("127.0.0.1:{port}")).err().unwrap();
        let line = format!("{e:#}");
        assert!(
            line.starts_with("--tev 127.0.0.1:") && !line.contains('\n'),
            "{line}"
        );
        assert!(Tev::connect("no-port").is_err());
    }
}
