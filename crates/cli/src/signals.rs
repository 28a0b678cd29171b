//! Ctrl-C (SIGINT), SIGTERM and SIGHUP during a render: the first asks the workers to stop
//! (they check before every sample) so that the image so far is written, normalised for the
//! samples actually taken, with `"interrupted": true` in the stats; a second one aborts at once
//! with exit status 130 and writes nothing.

use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};

static STOP: AtomicBool = AtomicBool::new(false);
static SIGNALS: AtomicU32 = AtomicU32::new(0);

/// The exit status after a second interruption (128 + SIGINT, as shells report it).
pub const ABORT_STATUS: i32 = 130;

/// Installs the handler (once per process) and returns the stop flag it sets. If the handler
/// cannot be installed, a warning is printed and the flag is never set.
pub fn stop_flag() -> &'static AtomicBool {
    static INSTALL: std::sync::Once = std::sync::Once::new();
    INSTALL.call_once(|| {
        let r = ctrlc::set_handler(|| {
            if SIGNALS.fetch_add(1, Ordering::SeqCst) == 0 {
                STOP.store(true, Ordering::SeqCst);
                eprintln!(
                    "\ninterrupted: stopping the workers and writing the image so far (interrupt again to abort)"
                );
            } else {
                eprintln!("\naborted: no output written");
                std::process::exit(ABORT_STATUS);
            }
        });
        if let Err(e) = r {
            eprintln!("warning: cannot handle Ctrl-C ({e}): an interruption will lose the render");
        }
    });
    &STOP
}
