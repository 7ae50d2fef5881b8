//! One headless Chromium driven over its DevTools pipe (`--remote-debugging-pipe`): Chromium
//! reads commands on its fd 3 and writes replies and events on its fd 4, each a JSON message
//! ended by a NUL byte. A pipe needs no port, no HTTP handshake and no websocket crate.

use anyhow::{Context, Result, anyhow, bail};
use serde_json::{Value, json};
use std::io::{BufRead, BufReader, PipeWriter, Write};
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

/// How long one command or one awaited event may take by default before the check gives up on
/// it: two minutes. An idle machine answers in well under a second; a 2-core machine shared
/// with several compilers once kept a page's load past the 30 s this used to be.
pub const TIMEOUT: Duration = Duration::from_secs(120);

/// Chromium sent nothing back in time: the reply to a command, or an event waited for.
#[derive(Debug)]
pub struct NoAnswer {
    /// The command or event waited for (`Page.navigate`, `Page.loadEventFired`).
    pub waited_for: String,
    /// How long it was waited for.
    pub after: Duration,
}

impl std::fmt::Display for NoAnswer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "no answer from chromium to {} within {} s",
            self.waited_for,
            self.after.as_secs_f64()
        )
    }
}

impl std::error::Error for NoAnswer {}

/// One headless Chromium, its DevTools pipe and the events seen while waiting for replies.
pub struct Browser {
    child: Child,
    to_browser: PipeWriter,
    from_browser: Receiver<Result<Value>>,
    next_id: u64,
    /// How long [`Browser::send`] and [`Browser::wait_event`] wait.
    timeout: Duration,
    /// Events (messages without an id) recorded since the caller last cleared them.
    pub events: Vec<Value>,
    _profile: tempfile::TempDir,
}

impl Browser {
    /// Starts `chromium` headless with a fresh profile, on about:blank; each command and each
    /// awaited event may then take up to `timeout`.
    pub fn launch(chromium: &Path, timeout: Duration) -> Result<Browser> {
        let profile = tempfile::Builder::new()
            .prefix("rlbook-browser-")
            .tempdir()?;
        let (to_browser_r, to_browser_w) = std::io::pipe()?;
        let (from_browser_r, from_browser_w) = std::io::pipe()?;
        // The child's ends move to fds 10 and above first, so that neither dup2 onto 3 or 4 in
        // the child can overwrite the other's source.
        let child_in = rustix::io::fcntl_dupfd_cloexec(&to_browser_r, 10)?;
        let child_out = rustix::io::fcntl_dupfd_cloexec(&from_browser_w, 10)?;
        drop((to_browser_r, from_browser_w));
        let mut cmd = Command::new(chromium);
        cmd.args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--no-default-browser-check",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--disable-extensions",
            "--allow-file-access-from-files",
            "--hide-scrollbars",
            "--remote-debugging-pipe",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .arg("about:blank")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null());
        let (in_fd, out_fd) = (child_in.as_raw_fd(), child_out.as_raw_fd());
        // SAFETY: runs in the forked child before exec and only makes dup2 system calls
        // (rustix calls the kernel directly: no allocation, no locks). The OwnedFds for 3 and 4
        // are forgotten, so nothing closes them before exec; dup2 clears their close-on-exec.
        unsafe {
            cmd.pre_exec(move || {
                for (from, to) in [(in_fd, 3), (out_fd, 4)] {
                    let mut target = OwnedFd::from_raw_fd(to);
                    let moved =
                        rustix::io::dup2(std::os::fd::BorrowedFd::borrow_raw(from), &mut target);
                    std::mem::forget(target);
                    moved?;
                }
                Ok(())
            });
        }
        let child = cmd
            .spawn()
            .with_context(|| format!("starting {}", chromium.display()))?;
        drop((child_in, child_out));
        let (tx, rx) = mpsc::channel();
        // Reads on a thread of its own so that every wait can have a deadline.
        std::thread::spawn(move || {
            let mut reader = BufReader::new(from_browser_r);
            loop {
                let mut msg = Vec::new();
                let message = match reader.read_until(0, &mut msg) {
                    Ok(_) if msg.last() == Some(&0) => {
                        msg.pop();
                        serde_json::from_slice(&msg).context("a DevTools message that is not JSON")
                    }
                    Ok(_) => Err(anyhow!("chromium closed the DevTools pipe")),
                    Err(e) => Err(e.into()),
                };
                let last = message.is_err();
                if tx.send(message).is_err() || last {
                    return;
                }
            }
        });
        Ok(Browser {
            child,
            to_browser: to_browser_w,
            from_browser: rx,
            next_id: 0,
            timeout,
            events: Vec::new(),
            _profile: profile,
        })
    }

    /// The next message, waiting until `deadline` at most ([`NoAnswer`] for `what` after
    /// `waited`).
    fn read_message(&self, deadline: Instant, what: &str, waited: Duration) -> Result<Value> {
        let left = deadline.saturating_duration_since(Instant::now());
        match self.from_browser.recv_timeout(left) {
            Ok(message) => message,
            Err(RecvTimeoutError::Timeout) => Err(NoAnswer {
                waited_for: what.to_string(),
                after: waited,
            }
            .into()),
            Err(RecvTimeoutError::Disconnected) => bail!("chromium closed the DevTools pipe"),
        }
    }

    /// Sends one command (to the page of `session`, or to the browser) and returns its result,
    /// waiting for it as long as the browser's timeout; events that arrive meanwhile are
    /// recorded in [`Browser::events`].
    pub fn send(&mut self, method: &str, params: Value, session: Option<&str>) -> Result<Value> {
        self.send_within(method, params, session, self.timeout)
    }

    /// [`Browser::send`], waiting `timeout` for the reply.
    fn send_within(
        &mut self,
        method: &str,
        params: Value,
        session: Option<&str>,
        timeout: Duration,
    ) -> Result<Value> {
        self.next_id += 1;
        let mut msg = json!({"id": self.next_id, "method": method, "params": params});
        if let Some(session) = session {
            msg["sessionId"] = json!(session);
        }
        let mut bytes = serde_json::to_vec(&msg)?;
        bytes.push(0);
        self.to_browser
            .write_all(&bytes)
            .context("writing to chromium's DevTools pipe (did it start?)")?;
        let deadline = Instant::now() + timeout;
        loop {
            let mut m = self.read_message(deadline, method, timeout)?;
            if m.get("id").and_then(Value::as_u64) == Some(self.next_id) {
                if let Some(error) = m.get("error") {
                    bail!("{method}: {error}");
                }
                return Ok(m.get_mut("result").map(Value::take).unwrap_or(json!({})));
            }
            self.events.push(m);
        }
    }

    /// Waits for the next event `method` of `session`, taking it from the recorded events if it
    /// has already arrived.
    pub fn wait_event(&mut self, method: &str, session: &str) -> Result<Value> {
        let matches = |e: &Value| {
            e.get("method").and_then(Value::as_str) == Some(method)
                && e.get("sessionId").and_then(Value::as_str) == Some(session)
        };
        if let Some(i) = self.events.iter().position(matches) {
            return Ok(self.events.remove(i));
        }
        let deadline = Instant::now() + self.timeout;
        loop {
            let m = self.read_message(deadline, method, self.timeout)?;
            if matches(&m) {
                return Ok(m);
            }
            self.events.push(m);
        }
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        // A browser that did not answer in time is not waited for again: killed at once.
        let grace = self.timeout.min(Duration::from_secs(5));
        let closed = self
            .send_within("Browser.close", json!({}), None, grace)
            .is_ok();
        let deadline = Instant::now() + if closed { 2 * grace } else { Duration::ZERO };
        while Instant::now() < deadline {
            match self.child.try_wait() {
                Ok(Some(_)) | Err(_) => return,
                Ok(None) => std::thread::sleep(Duration::from_millis(50)),
            }
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
