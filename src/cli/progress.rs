//! Progress of the long steps (bench jobs, simulations, training epochs), one helper for
//! every subcommand: an indicatif bar on a terminal, and when stderr is not a terminal
//! (a log file, a pipe, CI) a plain line every `CTSDG_PROGRESS_S` seconds (default 20)
//! and at the end: `bench: 12/40 jobs (30%), 1.5 jobs/min, ETA 18m40s, running 2`.
use ctsdg_sim::dataset::generate::WorkerMsg;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::time::{Duration, Instant};

/// Seconds between plain lines when stderr is not a terminal.
const DEFAULT_EVERY_S: f64 = 20.0;

/// A progress display: the bar (drawn only on a terminal) and the plain lines.
pub struct Progress {
    bar: ProgressBar,
    plain: Option<Plain>,
}

struct Plain {
    what: String,
    unit: String,
    every: Duration,
    /// When counting started (or restarted) and the position then, for the rate.
    start: Instant,
    start_pos: f64,
    last: Option<Instant>,
    pos: f64,
    len: f64,
    msg: String,
}

fn plain_every() -> Duration {
    let s = std::env::var("CTSDG_PROGRESS_S").ok().and_then(|v| v.parse::<f64>().ok()).filter(|s| s.is_finite() && *s >= 0.0);
    Duration::from_secs_f64(s.unwrap_or(DEFAULT_EVERY_S))
}

/// `1h02m`, `3m20s`, `45s`.
pub fn fmt_duration(d: Duration) -> String {
    let s = d.as_secs();
    match s {
        0..60 => format!("{s}s"),
        60..3600 => format!("{}m{:02}s", s / 60, s % 60),
        _ => format!("{}h{:02}m", s / 3600, (s % 3600) / 60),
    }
}

impl Plain {
    fn line(&self) -> String {
        let el = self.start.elapsed().as_secs_f64();
        let rate = if el > 0.0 { (self.pos - self.start_pos) / el } else { 0.0 };
        let pct = if self.len > 0.0 { 100.0 * self.pos / self.len } else { 0.0 };
        let num = |x: f64| if x.fract() == 0.0 { format!("{x:.0}") } else { format!("{x:.1}") };
        let mut s = format!("{}: {}/{} {} ({pct:.0}%)", self.what, num(self.pos), num(self.len), self.unit);
        // No rate or ETA before 1% is done: they would mean nothing yet.
        if rate > 0.0 && self.pos - self.start_pos >= 0.01 * self.len {
            let (r, per) = if rate >= 1.0 { (rate, "s") } else { (rate * 60.0, "min") };
            s += &format!(", {r:.2} {}/{per}", self.unit);
            let left = ((self.len - self.pos) / rate).max(0.0);
            s += &format!(", ETA {}", fmt_duration(Duration::from_secs_f64(left.min(1e9))));
        }
        s += &format!(", {} elapsed", fmt_duration(self.start.elapsed()));
        if !self.msg.is_empty() {
            s += &format!(", {}", self.msg);
        }
        s
    }

    fn maybe_print(&mut self, force: bool) {
        let due = self.last.is_none_or(|l| l.elapsed() >= self.every);
        if force || due {
            eprintln!("{}", self.line());
            self.last = Some(Instant::now());
        }
    }
}

impl Progress {
    /// A bar with `template` (indicatif syntax) and, off a terminal, plain lines naming
    /// `what` and counting in `unit`.
    pub fn new(what: &str, unit: &str, template: &str) -> Progress {
        let bar = ProgressBar::new(0);
        bar.set_style(ProgressStyle::with_template(template).expect("valid template").progress_chars("=> "));
        Self::with_bar(bar, what, unit)
    }

    /// Plain lines only (the caller draws its own bars, or none).
    pub fn plain_only(what: &str, unit: &str) -> Progress {
        Self::with_bar(ProgressBar::hidden(), what, unit)
    }

    /// Nothing at all (`--quiet`).
    pub fn hidden() -> Progress {
        Progress { bar: ProgressBar::hidden(), plain: None }
    }

    fn with_bar(bar: ProgressBar, what: &str, unit: &str) -> Progress {
        let plain = (!std::io::stderr().is_terminal()).then(|| Plain {
            what: what.to_string(),
            unit: unit.to_string(),
            every: plain_every(),
            start: Instant::now(),
            start_pos: 0.0,
            last: None,
            pos: 0.0,
            len: 0.0,
            msg: String::new(),
        });
        Progress { bar, plain }
    }

    /// The indicatif bar (for prefixes, spinners and ticks).
    pub fn bar(&self) -> &ProgressBar {
        &self.bar
    }

    /// Starts counting `len` items of which `done` are done already (they do not count
    /// towards the rate).
    pub fn start(&mut self, len: u64, done: u64) {
        self.bar.set_length(len);
        self.bar.set_position(done);
        self.bar.reset_eta();
        if let Some(p) = &mut self.plain {
            (p.len, p.pos, p.start_pos, p.start) = (len as f64, done as f64, done as f64, Instant::now());
            p.maybe_print(true);
        }
    }

    /// Sets the position (fractional positions only show in the plain lines).
    pub fn set_fraction(&mut self, pos: f64) {
        self.bar.set_position(pos as u64);
        if let Some(p) = &mut self.plain {
            p.pos = pos;
            p.maybe_print(false);
        }
    }

    pub fn set_position(&mut self, pos: u64) {
        self.set_fraction(pos as f64);
    }

    pub fn inc(&mut self, n: u64) {
        let pos = self.bar.position() + n;
        self.set_position(pos);
    }

    /// Position and message at once (one plain line shows both).
    pub fn update(&mut self, pos: f64, msg: String) {
        self.bar.set_position(pos as u64);
        if let Some(p) = &mut self.plain {
            p.pos = pos;
            p.msg.clone_from(&msg);
            p.maybe_print(false);
        }
        self.bar.set_message(msg);
    }

    pub fn set_message(&mut self, msg: String) {
        if let Some(p) = &mut self.plain {
            p.msg.clone_from(&msg);
            p.maybe_print(false);
        }
        self.bar.set_message(msg);
    }

    /// A line above the bar (or a plain line).
    pub fn println(&self, line: String) {
        println_above(&self.bar, line);
    }

    /// Clears the bar; off a terminal, prints the last plain line.
    pub fn finish(&mut self) {
        self.bar.finish_and_clear();
        if let Some(p) = &mut self.plain {
            if p.len > 0.0 {
                p.maybe_print(true);
            }
            p.len = 0.0;
        }
    }
}

/// A line on stderr above `bar`; a plain line when the bar is hidden (not a terminal),
/// where indicatif's own `println` prints nothing.
pub fn println_above(bar: &ProgressBar, line: String) {
    if bar.is_hidden() {
        eprintln!("{line}");
    } else {
        bar.println(line);
    }
}

/// What a simulation step is about to do and roughly how long it takes (printed before
/// it starts): `simulating 3 domain(s) (A, B, C) into DIR with preset 'quick' (...)`.
pub fn sim_plan_line(domains: &[&str], dir: &std::path::Path, preset_name: &str, spec: &ctsdg_sim::scenario::Preset, workers: usize) -> String {
    let (typical_s, max_s) = ctsdg_sim::bench::data::estimate_wall_s(domains.len(), workers, spec);
    format!(
        "simulating {} domain(s) ({}) into {} with extraction preset '{preset_name}' ({} samples per class, at most {:.0} simulated s each): roughly {}, at most {} on {workers} worker(s)",
        domains.len(),
        domains.join(", "),
        dir.display(),
        spec.samples_per_class,
        spec.time_limit_s,
        fmt_duration(Duration::from_secs_f64(typical_s)),
        fmt_duration(Duration::from_secs_f64(max_s)),
    )
}

/// How far along a domain's simulation is, in [0, 1]: simulated time against its limit,
/// or samples kept against those wanted, whichever is further.
pub fn sim_fraction(p: &ctsdg_sim::dataset::generate::Progress) -> f64 {
    let frac_t = p.t_s / p.limit_s;
    let frac_n = p.kept[0].min(p.kept[1]) as f64 / p.wanted.max(1) as f64;
    frac_t.max(frac_n).clamp(0.0, 1.0)
}

/// The simulations of several domains as one count (`simulate: 1.4/3 domains`), with
/// each domain's state (`FT-1 120/250  FT-2 done`) as the message.
pub struct SimProgress {
    progress: Progress,
    domains: Vec<String>,
    frac: Vec<f64>,
    state: Vec<String>,
}

impl SimProgress {
    /// Plain lines only; `what` names the step (`simulate`, `bench datasets`).
    pub fn new(what: &str, domains: Vec<String>) -> SimProgress {
        let mut progress = Progress::plain_only(what, "domains");
        progress.start(domains.len() as u64, 0);
        let n = domains.len();
        SimProgress { progress, domains, frac: vec![0.0; n], state: vec!["waiting".into(); n] }
    }

    /// Records a worker's message about domain `i` (an unknown index is ignored).
    pub fn on_msg(&mut self, i: usize, m: &WorkerMsg) {
        if i >= self.domains.len() {
            return;
        }
        match m {
            WorkerMsg::Progress(p) => {
                self.frac[i] = sim_fraction(p);
                self.state[i] = format!("{}/{}", p.kept[0].min(p.kept[1]), p.wanted);
            }
            WorkerMsg::Done(_) => (self.frac[i], self.state[i]) = (1.0, "done".into()),
            WorkerMsg::Failed(_) => (self.frac[i], self.state[i]) = (1.0, "FAILED".into()),
        }
        let msg = self.summary();
        self.progress.update(self.frac.iter().sum(), msg);
    }

    /// Like [`Self::on_msg`], by domain name.
    pub fn on_domain_msg(&mut self, domain: &str, m: &WorkerMsg) {
        if let Some(i) = self.domains.iter().position(|d| d == domain) {
            self.on_msg(i, m);
        }
    }

    /// Every domain's state, `A 3/12  B done`.
    pub fn summary(&self) -> String {
        self.domains.iter().zip(&self.state).map(|(d, s)| format!("{d} {s}")).collect::<Vec<_>>().join("  ")
    }

    pub fn finish(&mut self) {
        self.progress.finish();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plain_line_shows_count_rate_and_eta() {
        let p = Plain {
            what: "bench".into(),
            unit: "jobs".into(),
            every: Duration::ZERO,
            start: Instant::now() - Duration::from_secs(60),
            start_pos: 2.0,
            last: None,
            pos: 12.0,
            len: 42.0,
            msg: "running 2".into(),
        };
        let l = p.line();
        // 10 jobs in 60 s: 10 jobs/min, 30 left: 3 minutes.
        assert!(l.starts_with("bench: 12/42 jobs (29%), 10.00 jobs/min, ETA 3m00s, 1m00s elapsed, running 2"), "{l}");
    }

    #[test]
    fn durations_read_like_a_clock() {
        assert_eq!(fmt_duration(Duration::from_secs(45)), "45s");
        assert_eq!(fmt_duration(Duration::from_secs(200)), "3m20s");
        assert_eq!(fmt_duration(Duration::from_secs(3720)), "1h02m");
    }
}

/// Installs the Ctrl-C (and SIGTERM, SIGHUP) handler of a long command: the first
/// signal asks the worker pools to stop ([`ctsdg_sim::worker::request_stop`]: running
/// workers are ended, finished work stays, and the command says what it finished and
/// how to resume); a second one exits at once with 130 (the workers die with this
/// process, see [`ctsdg_sim::worker`]).
pub fn stop_on_interrupt() -> anyhow::Result<()> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static PRESSES: AtomicUsize = AtomicUsize::new(0);
    ctrlc::set_handler(|| {
        if PRESSES.fetch_add(1, Ordering::SeqCst) >= 1 {
            std::process::exit(130);
        }
        ctsdg_sim::worker::request_stop();
    })
    .map_err(|e| anyhow::anyhow!("installing the Ctrl-C handler: {e}"))
}
