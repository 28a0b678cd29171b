//! `--display-server HOST:PORT`: the image streamed to the [tev](https://github.com/Tom94/tev)
//! viewer while it renders, over tev's TCP IPC protocol (as pbrt-v4's `--display-server`).
//!
//! Start `tev` first (it listens on 127.0.0.1:14158 by default), then
//! `mlt render SCENE --display-server 127.0.0.1:14158`.
//!
//! The protocol: a stream of packets, each a little-endian `u32` length (of the whole packet,
//! these four bytes included), a type byte, then the fields, integers little-endian and strings
//! NUL-terminated. Two packet types are used, the two pbrt-v4 uses:
//!
//! - **CreateImage** (type 4): `u8` grab focus, image name, `i32` width, `i32` height, `i32`
//!   channel count, the channel names. tev opens a black image (replacing one of that name).
//! - **UpdateImage** (type 3): `u8` grab focus, image name, channel name, `i32` x, y, width,
//!   height of a tile, then width · height `f32` values of that channel, row by row.
//!
//! The channels are named `R`, `G` and `B`, which tev shows as one RGB layer. The image is sent
//! in tiles of [`TILE`] × [`TILE`] pixels, one packet per tile and channel.
//!
//! Sending runs on a thread of its own and only ever sends the latest image it was given, so a
//! slow viewer never holds up the render. If the viewer cannot be reached or goes away, one
//! warning is printed and the render goes on without it.

use render::film::image::Image;
use std::io::Write;
use std::net::{TcpStream, ToSocketAddrs};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

/// tev's packet type that opens a new (black) image.
pub const CREATE_IMAGE: u8 = 4;
/// tev's packet type that sets one channel of a rectangle of an open image.
pub const UPDATE_IMAGE: u8 = 3;
/// Side of the tiles the image is sent in (pbrt-v4's size: 64 KiB of values per packet).
pub const TILE: usize = 128;
/// The channel names: tev shows `R`, `G`, `B` as one colour layer.
pub const CHANNELS: [&str; 3] = ["R", "G", "B"];

/// Seconds between the images of the Metropolis integrators when `--preview-every` is not given
/// (the sample integrators send one after every pass).
pub const CHAIN_PREVIEW_SECONDS: f64 = 1.0;

/// How long connecting and each write may take before the viewer counts as gone.
const TIMEOUT: Duration = Duration::from_secs(3);

/// A packet being written: the length is filled in by [`Packet::finish`].
struct Packet(Vec<u8>);

impl Packet {
    fn new(kind: u8, capacity: usize) -> Packet {
        let mut v = Vec::with_capacity(capacity + 5);
        v.extend_from_slice(&[0, 0, 0, 0, kind]);
        Packet(v)
    }
    fn u8(&mut self, v: u8) {
        self.0.push(v);
    }
    fn i32(&mut self, v: i32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f32(&mut self, v: f32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    /// A NUL-terminated string (a NUL inside `s` would end it early: it is dropped).
    fn str(&mut self, s: &str) {
        self.0.extend(s.bytes().filter(|&b| b != 0));
        self.0.push(0);
    }
    fn finish(mut self) -> Vec<u8> {
        let n = self.0.len() as u32;
        self.0[..4].copy_from_slice(&n.to_le_bytes());
        self.0
    }
}

/// The CreateImage packet of an image `name` of `width` × `height` with `channels`.
pub fn create_image_packet(name: &str, width: usize, height: usize, channels: &[&str]) -> Vec<u8> {
    let mut p = Packet::new(CREATE_IMAGE, name.len() + 16 + channels.len() * 4);
    p.u8(1); // grab focus
    p.str(name);
    p.i32(width as i32);
    p.i32(height as i32);
    p.i32(channels.len() as i32);
    for c in channels {
        p.str(c);
    }
    p.finish()
}

/// The UpdateImage packet setting `channel` of the tile at (`x`, `y`) of size `w` × `h` to
/// `values` (`w · h` of them, row by row).
pub fn update_image_packet(
    name: &str,
    channel: &str,
    (x, y, w, h): (usize, usize, usize, usize),
    values: impl Iterator<Item = f32>,
) -> Vec<u8> {
    let mut p = Packet::new(UPDATE_IMAGE, name.len() + channel.len() + 19 + 4 * w * h);
    p.u8(0); // grab focus
    p.str(name);
    p.str(channel);
    for v in [x, y, w, h] {
        p.i32(v as i32);
    }
    for v in values {
        p.f32(v);
    }
    p.finish()
}

/// Every packet that shows `img` as the image `name`: one per tile and channel.
pub fn image_packets(name: &str, img: &Image) -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    for y0 in (0..img.height).step_by(TILE) {
        for x0 in (0..img.width).step_by(TILE) {
            let (w, h) = (TILE.min(img.width - x0), TILE.min(img.height - y0));
            for (c, channel) in CHANNELS.iter().enumerate() {
                let values = (y0..y0 + h)
                    .flat_map(|y| (x0..x0 + w).map(move |x| (x, y)))
                    .map(|(x, y)| img.pixels[y * img.width + x].to_array()[c]);
                out.push(update_image_packet(name, channel, (x0, y0, w, h), values));
            }
        }
    }
    out
}

/// What the caller hands the sending thread.
#[derive(Default)]
struct Mailbox {
    /// The latest image not yet sent.
    latest: Option<Image>,
    /// No more images will come: send `latest` (if any) and stop.
    closed: bool,
}

/// A connection to a tev viewer, fed from the render with [`Display::show`].
pub struct Display {
    mailbox: Arc<(Mutex<Mailbox>, Condvar)>,
    thread: Option<JoinHandle<()>>,
}

impl Display {
    /// Starts streaming to the viewer at `address` (`HOST:PORT`) under the image name `name`.
    /// Connecting happens on the sending thread: an unreachable viewer is a warning there,
    /// never an error of the render.
    pub fn connect(address: &str, name: String) -> Display {
        let mailbox: Arc<(Mutex<Mailbox>, Condvar)> = Arc::default();
        let address = address.to_string();
        let shared = mailbox.clone();
        let thread = std::thread::Builder::new()
            .name("tev".into())
            .spawn(move || {
                if let Err(e) = stream(&address, &name, &shared) {
                    eprintln!("warning: display server {address}: {e}; rendering goes on without it");
                    // Take no more images.
                    shared.0.lock().unwrap_or_else(|p| p.into_inner()).closed = true;
                }
            })
            .ok();
        Display { mailbox, thread }
    }

    /// Queues `img` to be shown (replacing an image queued before and not yet sent).
    pub fn show(&self, img: &Image) {
        let (lock, wake) = &*self.mailbox;
        let mut m = lock.lock().unwrap_or_else(|p| p.into_inner());
        if !m.closed {
            m.latest = Some(img.clone());
            wake.notify_one();
        }
    }

    /// Shows `img` as the final image and waits until it is sent (or the viewer is gone).
    pub fn finish(mut self, img: &Image) {
        self.show(img);
        self.close();
    }

    fn close(&mut self) {
        {
            let (lock, wake) = &*self.mailbox;
            lock.lock().unwrap_or_else(|p| p.into_inner()).closed = true;
            wake.notify_one();
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for Display {
    fn drop(&mut self) {
        self.close();
    }
}

/// The sending thread: connects, then sends each image it is given until the mailbox closes.
fn stream(address: &str, name: &str, mailbox: &(Mutex<Mailbox>, Condvar)) -> std::io::Result<()> {
    let mut socket = connect(address)?;
    let mut size = None;
    loop {
        let img = {
            let (lock, wake) = mailbox;
            let mut m = lock.lock().unwrap_or_else(|p| p.into_inner());
            loop {
                if let Some(img) = m.latest.take() {
                    break img;
                }
                if m.closed {
                    return Ok(());
                }
                m = wake.wait(m).unwrap_or_else(|p| p.into_inner());
            }
        };
        if size != Some((img.width, img.height)) {
            socket.write_all(&create_image_packet(name, img.width, img.height, &CHANNELS))?;
            size = Some((img.width, img.height));
        }
        for p in image_packets(name, &img) {
            socket.write_all(&p)?;
        }
        socket.flush()?;
    }
}

fn connect(address: &str) -> std::io::Result<TcpStream> {
    let mut last = None;
    for a in address.to_socket_addrs()? {
        match TcpStream::connect_timeout(&a, TIMEOUT) {
            Ok(s) => {
                s.set_write_timeout(Some(TIMEOUT))?;
                s.set_nodelay(true)?;
                return Ok(s);
            }
            Err(e) => last = Some(e),
        }
    }
    Err(last.unwrap_or_else(|| std::io::Error::other("the address resolves to nothing")))
}

#[cfg(test)]
mod tests {
    use super::*;
    use render::Rgb;

    #[test]
    fn packets_have_tevs_layout() {
        let p = create_image_packet("a", 3, 2, &CHANNELS);
        assert_eq!(u32::from_le_bytes(p[0..4].try_into().unwrap()) as usize, p.len());
        assert_eq!(&p[4..8], &[CREATE_IMAGE, 1, b'a', 0]);
        assert_eq!(&p[8..20], &[3, 0, 0, 0, 2, 0, 0, 0, 3, 0, 0, 0]);
        assert_eq!(&p[20..], b"R\0G\0B\0");

        let img = Image {
            width: 130,
            height: 2,
            pixels: (0..260).map(|i| Rgb::new(i as f32, 0.5, -1.0)).collect(),
        };
        let ps = image_packets("a", &img);
        // Two tiles across (128 + 2 pixels), three channels each.
        assert_eq!(ps.len(), 6);
        let last = &ps[3]; // the second tile's R
        assert_eq!(u32::from_le_bytes(last[0..4].try_into().unwrap()) as usize, last.len());
        assert_eq!(&last[4..10], &[UPDATE_IMAGE, 0, b'a', 0, b'R', 0]);
        let ints: Vec<i32> = (0..4)
            .map(|k| i32::from_le_bytes(last[10 + 4 * k..14 + 4 * k].try_into().unwrap()))
            .collect();
        assert_eq!(ints, [128, 0, 2, 2]);
        let vals: Vec<f32> = last[26..]
            .chunks(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(vals, [128.0, 129.0, 258.0, 259.0]);
    }
}
