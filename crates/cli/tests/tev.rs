//! `mlt render --display-server HOST:PORT` against a receiving server of our own on 127.0.0.1
//! that decodes tev's IPC packets (as tev's `Ipc.cpp` reads them: a little-endian u32 length
//! that counts itself, a type byte, NUL-terminated strings, little-endian numbers): the image
//! arrives in channels R, G, B, more than once while it renders, and its last state is the
//! image written to disk; a viewer that closes the connection or is not there does not stop
//! the render, and costs one warning.

use crate::CORNELL;
use std::io::Read;
use std::net::{TcpListener, TcpStream};
use std::path::PathBuf;
use std::process::{Command, Output};
use std::thread::JoinHandle;

fn mlt() -> Command {
    Command::new(env!("CARGO_BIN_EXE_mlt"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mlt-tev-test-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// What the server saw: the images created, and per update the image name, channel and tile.
#[derive(Default, Debug)]
struct Received {
    /// (name, width, height, channel names) of each CreateImage.
    created: Vec<(String, i32, i32, Vec<String>)>,
    /// (name, channel, x, y, w, h) of each UpdateImage.
    updates: Vec<(String, String, i32, i32, i32, i32)>,
    /// The image as the updates left it: per channel, width · height values.
    channels: Vec<Vec<f32>>,
    /// Pixels of each channel that no update set.
    unset: Vec<usize>,
}

/// Reads packets off `s` until the client closes the connection.
fn decode(mut s: TcpStream) -> Received {
    let mut r = Received::default();
    let mut width = 0usize;
    loop {
        let mut len = [0u8; 4];
        if s.read_exact(&mut len).is_err() {
            return r;
        }
        let len = u32::from_le_bytes(len) as usize;
        assert!(len >= 5, "a packet of {len} bytes");
        let mut body = vec![0u8; len - 4];
        s.read_exact(&mut body).expect("a truncated packet");
        let mut at = 0usize;
        let u8_ = |at: &mut usize| {
            *at += 1;
            body[*at - 1]
        };
        let kind = u8_(&mut at);
        let _grab_focus = u8_(&mut at);
        let string = |at: &mut usize| {
            let end = *at
                + body[*at..]
                    .iter()
                    .position(|&b| b == 0)
                    .expect("an unterminated string");
            let s = String::from_utf8(body[*at..end].to_vec()).unwrap();
            *at = end + 1;
            s
        };
        let i32_ = |at: &mut usize| {
            *at += 4;
            i32::from_le_bytes(body[*at - 4..*at].try_into().unwrap())
        };
        match kind {
            4 => {
                let name = string(&mut at);
                let (w, h, n) = (i32_(&mut at), i32_(&mut at), i32_(&mut at));
                let names: Vec<String> = (0..n).map(|_| string(&mut at)).collect();
                assert_eq!(at, body.len(), "CreateImage has trailing bytes");
                width = w as usize;
                r.channels = vec![vec![f32::NAN; (w * h) as usize]; names.len()];
                r.unset = vec![(w * h) as usize; names.len()];
                r.created.push((name, w, h, names));
            }
            3 => {
                let name = string(&mut at);
                let channel = string(&mut at);
                let (x, y, w, h) = (i32_(&mut at), i32_(&mut at), i32_(&mut at), i32_(&mut at));
                let values: Vec<f32> = body[at..]
                    .chunks_exact(4)
                    .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
                    .collect();
                assert_eq!(values.len(), (w * h) as usize, "UpdateImage: values for {w}x{h}");
                let (_, _, _, names) = r.created.last().expect("UpdateImage before CreateImage");
                let c = names.iter().position(|n| *n == channel).expect("an unknown channel");
                for (i, v) in values.iter().enumerate() {
                    let p = (y as usize + i / w as usize) * width + x as usize + i % w as usize;
                    if r.channels[c][p].is_nan() {
                        r.unset[c] -= 1;
                    }
                    r.channels[c][p] = *v;
                }
                r.updates.push((name, channel, x, y, w, h));
            }
            other => panic!("unexpected packet type {other}"),
        }
    }
}

/// A server on a free port of 127.0.0.1 that decodes what one client sends.
fn server() -> (String, JoinHandle<Received>) {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let address = listener.local_addr().unwrap().to_string();
    let t = std::thread::spawn(move || decode(listener.accept().unwrap().0));
    (address, t)
}

fn render(address: &str, out: &PathBuf, extra: &[&str]) -> Output {
    let mut c = mlt();
    c.args([
        "render",
        CORNELL,
        "--resolution",
        "20x12",
        "--max-depth",
        "3",
        "--threads",
        "2",
        "-q",
    ])
    .args(extra)
    .args(["--display-server", address, "-o"])
    .arg(out);
    c.output().unwrap()
}

fn warnings(out: &Output) -> Vec<String> {
    String::from_utf8_lossy(&out.stderr)
        .lines()
        .filter(|l| l.contains("display server"))
        .map(str::to_string)
        .collect()
}

/// The image arrives as RGB, is updated while rendering, and ends as the image written.
fn check_stream(integrator_args: &[&str], name: &str) {
    let (address, t) = server();
    let out_path = tmp(&format!("{name}.pfm"));
    let out = render(&address, &out_path, integrator_args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(warnings(&out).is_empty(), "{:?}", warnings(&out));
    let r = t.join().unwrap();
    assert_eq!(r.created.len(), 1, "{:?}", r.created);
    let (image, w, h, channels) = &r.created[0];
    assert_eq!((*w, *h), (20, 12));
    assert_eq!(channels, &["R", "G", "B"]);
    assert!(r.updates.iter().all(|u| &u.0 == image), "updates name another image");
    assert_eq!(r.unset, [0, 0, 0], "pixels never sent");
    // One packet per channel per image here (a single tile): count the images sent.
    let images = r.updates.iter().filter(|u| u.1 == "R").count();
    assert!(images >= 2, "{name}: only {images} image(s) sent while rendering");
    let written = render::film::io::read_image(&out_path).unwrap();
    for (i, p) in written.pixels.iter().enumerate() {
        assert_eq!(
            [r.channels[0][i], r.channels[1][i], r.channels[2][i]],
            p.to_array(),
            "{name}: pixel {i} of the last image sent is not the one written"
        );
    }
}

#[test]
fn path_tracer_streams_every_pass() {
    // Passes of about 1 s after a short first one: 4 s gives several even on a loaded machine
    // (at 1.5 s, one pass now and then took it all).
    check_stream(&["--integrator", "path", "--time", "4"], "path");
}

#[test]
fn metropolis_streams_every_preview_interval() {
    check_stream(
        &[
            "--integrator",
            "mlt",
            // About 2.3 rounds of the chain driver (2^20 mutations each, a preview after each
            // but the last): whatever the load, two previews and the final image.
            "--mpp",
            "10000",
            "--preview-every",
            "0.05",
            "--bootstrap",
            "2000",
            "--chains",
            "16",
        ],
        "mlt",
    );
}

#[test]
fn a_viewer_that_goes_away_costs_one_warning_not_the_render() {
    // The viewer accepts, then closes the connection unread.
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let address = listener.local_addr().unwrap().to_string();
    let t = std::thread::spawn(move || drop(listener.accept().unwrap()));
    let out_path = tmp("closed.pfm");
    let out = render(&address, &out_path, &["--integrator", "path", "--time", "1.5"]);
    t.join().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(warnings(&out).len(), 1, "{:?}", warnings(&out));
    let img = render::film::io::read_image(&out_path).unwrap();
    assert!(img.mean_luminance() > 0.0, "the render stopped");

    // No viewer at all: the port of a listener just closed.
    let address = TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .to_string();
    let out = render(&address, &tmp("absent.pfm"), &["--integrator", "path", "--spp", "2"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(warnings(&out).len(), 1, "{:?}", warnings(&out));
}
