//! Progress on stderr: a bar with rate and ETA on a terminal, a plain line now and then in a log;
//! [`Reporter`] turns the library's [`granvdf::progress::Progress`] events into these.

use std::sync::Mutex;

/// Progress of a long command: a bar with rate and ETA on a terminal; otherwise (a log file, a
/// batch job) a plain line on stderr at most every `GRANVDF_PROGRESS_EVERY` seconds (default 30).
#[derive(Clone)]
pub struct Progress {
    bar: indicatif::ProgressBar,
    plain: Option<std::sync::Arc<Mutex<Plain>>>,
}

struct Plain {
    unit: String,
    message: String,
    len: u64,
    pos: u64,
    start: std::time::Instant,
    last: std::time::Instant,
    every: f64,
}

impl Plain {
    fn report(&mut self, force: bool) {
        let now = std::time::Instant::now();
        if !force && now.duration_since(self.last).as_secs_f64() < self.every {
            return;
        }
        self.last = now;
        let el = now.duration_since(self.start).as_secs_f64();
        let rate = self.pos as f64 / el.max(1e-9);
        let eta = if rate > 0.0 && self.len > self.pos {
            format!(", ETA {:.0} s", (self.len - self.pos) as f64 / rate)
        } else {
            String::new()
        };
        let pct = if self.len > 0 {
            format!("{:.1} % ", 100.0 * self.pos as f64 / self.len as f64)
        } else {
            String::new()
        };
        let rate = if rate >= 10.0 {
            format!("{rate:.0}")
        } else {
            format!("{rate:.3}")
        };
        eprintln!(
            "granvdf: {pct}({} / {} {}), {rate} {}/s after {:.1} s{eta}{}",
            self.pos,
            self.len,
            self.unit,
            self.unit,
            el,
            if self.message.is_empty() {
                String::new()
            } else {
                format!("; {}", self.message)
            }
        );
    }
}

impl Progress {
    pub fn inc(&self, n: u64) {
        self.bar.inc(n);
        if let Some(p) = &self.plain {
            let mut p = p.lock().expect("progress lock");
            p.pos += n;
            p.report(false);
        }
    }

    pub fn set_position(&self, pos: u64) {
        self.bar.set_position(pos);
        if let Some(p) = &self.plain {
            let mut p = p.lock().expect("progress lock");
            p.pos = pos;
            p.report(false);
        }
    }

    /// A short state shown beside the bar (the current T, say).
    pub fn set_message(&self, m: String) {
        if let Some(p) = &self.plain {
            p.lock().expect("progress lock").message = m.clone();
        }
        self.bar.set_message(m);
    }

    pub fn set_length(&self, len: u64) {
        self.bar.set_length(len);
        if let Some(p) = &self.plain {
            p.lock().expect("progress lock").len = len;
        }
    }

    /// Clears the bar; the plain form ends with a last line.
    pub fn finish_and_clear(&self) {
        self.bar.finish_and_clear();
        if let Some(p) = &self.plain {
            let mut p = p.lock().expect("progress lock");
            if p.start.elapsed().as_secs_f64() >= p.every {
                p.report(true);
            }
        }
    }
}

/// The progress of `total` units (steps, runs, points).
pub fn progress_bar(total: u64, unit: &str) -> Progress {
    use std::io::IsTerminal;
    let pb = indicatif::ProgressBar::new(total);
    let style = indicatif::ProgressStyle::with_template(&format!(
        "{{spinner}} [{{elapsed_precise}}] {{wide_bar}} {{pos}}/{{len}} {unit} ({{per_sec}}, ETA {{eta}}) {{msg}}"
    ))
    .expect("valid progress template");
    pb.set_style(style);
    let plain = (!std::io::stderr().is_terminal()).then(|| {
        let every = std::env::var("GRANVDF_PROGRESS_EVERY")
            .ok()
            .and_then(|v| v.parse::<f64>().ok())
            .filter(|v| *v >= 0.0)
            .unwrap_or(30.0);
        let now = std::time::Instant::now();
        std::sync::Arc::new(Mutex::new(Plain {
            unit: unit.to_string(),
            message: String::new(),
            len: total,
            pos: 0,
            start: now,
            last: now,
            every,
        }))
    });
    Progress { bar: pb, plain }
}

/// A bar that shows nothing (`--quiet`).
pub fn hidden_bar() -> Progress {
    Progress {
        bar: indicatif::ProgressBar::hidden(),
        plain: None,
    }
}

/// The library's progress events on stderr: a bar per `start`, each note a line (printed above
/// the bar, which is redrawn below it).
#[derive(Default)]
pub struct Reporter {
    bar: Mutex<Option<Progress>>,
}

impl granvdf::progress::Progress for Reporter {
    fn start(&self, total: u64, unit: &str) {
        let mut b = self.bar.lock().expect("progress lock");
        if let Some(old) = b.take() {
            old.finish_and_clear();
        }
        *b = Some(progress_bar(total, unit));
    }

    fn advance(&self, n: u64) {
        if let Some(b) = &*self.bar.lock().expect("progress lock") {
            b.inc(n);
        }
    }

    fn finish(&self) {
        if let Some(b) = self.bar.lock().expect("progress lock").take() {
            b.finish_and_clear();
        }
    }

    fn note(&self, line: &str) {
        match &*self.bar.lock().expect("progress lock") {
            Some(b) => b.bar.suspend(|| eprintln!("{line}")),
            None => eprintln!("{line}"),
        }
    }
}
