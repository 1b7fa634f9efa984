//! The viewer's state and its frame: files in, work slices for the engines, the snapshot of
//! the shown window (computed only when the window or the method changes), the panels, and
//! the commands the widgets emitted, applied once at the end of the frame. The layout is in
//! `super::layout`, saving in [`super::save`].

use super::command::Command;
use super::intake::{Delivery, Intake, adds_to_open};
use super::map_view::{ImageKey, MapTextures, MapView};
use super::session::{Session, Work};
use super::settings::Settings;
use super::time_control::{TimeCommand, TimeControl};
use crate::drill::Drill;
use crate::engine::{Method, Snapshot};
use crate::formats::{self, Limits};
use web_time::{Duration, Instant};

/// The most fusing takes of a frame that is quick anyway: half a 60 Hz frame.
pub const FRAME_BUDGET: Duration = Duration::from_millis(8);

/// The least: the step that is always taken (one node's scans of a window) and no more.
const LEAST_BUDGET: Duration = Duration::from_millis(1);

/// While it ingests the viewer keeps 30 frames a second where the rest of its frame allows.
/// Fusing is paced to frames of a 36th of a second, a fifth of headroom over the 30th: a frame
/// that misses its 33 ms takes 50 on a 60 Hz display, and paced to the 30th itself the frame
/// rate hovered around 30 and fell under it in about half the runs. Paced to the 36th, it fell
/// under only in the machine's slow stretches, by at most 1.1 fps (docs/performance.md, "The
/// viewer's frames without a GPU").
const AIMED_FRAME_S: f32 = 1.0 / 36.0;

/// When the rest of a frame alone is slower than this (a software renderer on a weak
/// machine), fusing less would not bring 30 fps back: fusing takes a sixth of the frame (11 ms
/// or more), at most this.
const SLOW_FRAME_S: f32 = 1.0 / 15.0;
const SLOW_FRAME_BUDGET: Duration = Duration::from_millis(30);

/// The time fusing may take in a frame, from the recent frames' length `frame_s` and the part
/// of it that fusing took, `fusing_s` (both smoothed). Fusing gets what the rest of a frame
/// leaves of a 36th of a second, between 1 and 8 ms. A frame's parts add up where the
/// display waits for its drawing: a browser drawing in software (headless Chromium here)
/// starts the next frame once the last is drawn, so every millisecond fusing takes is a
/// millisecond more a frame (docs/performance.md).
pub fn ingest_budget(frame_s: f32, fusing_s: f32) -> Duration {
    if !(frame_s.is_finite() && fusing_s.is_finite()) || frame_s <= 0.0 {
        return FRAME_BUDGET;
    }
    let rest = (frame_s - fusing_s).max(0.0);
    if rest >= SLOW_FRAME_S {
        return Duration::from_secs_f32(frame_s.min(4.0) / 6.0).min(SLOW_FRAME_BUDGET);
    }
    Duration::from_secs_f32((AIMED_FRAME_S - rest).max(0.0)).clamp(LEAST_BUDGET, FRAME_BUDGET)
}

/// While the view follows a drill that is still being ingested, the map is refreshed at most
/// this often, so that the budget goes to ingesting.
const FOLLOW_REFRESH_S: f64 = 0.1;

/// A file set waits one frame before it is read, so the progress bar says so first.
#[derive(Debug)]
struct Queued {
    files: Vec<(String, Vec<u8>)>,
    shown: bool,
}

/// The viewer's frames: how many, how fast (smoothed), and what the last ones spent.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameStats {
    /// Frames the viewer has drawn since it started.
    pub frames: u64,
    pub fps: f32,
    /// Windows ingested in the last frame.
    pub ingested: usize,
    /// Milliseconds of the last frames spent ingesting, and in the rest of the viewer's frame
    /// (snapshot, images, layout; not the GPU), smoothed.
    pub ingest_ms: f32,
    pub ui_ms: f32,
}

#[derive(Debug)]
pub struct ViewerApp {
    pub(super) settings: Settings,
    pub(super) session: Option<Session>,
    /// The drill that was open before the one now loading; Cancel goes back to it.
    pub(super) previous: Option<(Session, TimeControl)>,
    /// A new drill is being fused for the first time (Cancel applies).
    pub(super) loading: bool,
    /// Changes whenever `session` is replaced, so that cached images are redrawn.
    pub(super) generation: u64,
    pub(super) time: TimeControl,
    pub(super) view: MapView,
    pub(super) textures: MapTextures,
    pub(super) snapshot: Option<(ImageKey, Snapshot)>,
    snapshot_at: Option<Instant>,
    pub(super) intake: Intake,
    /// File sets delivered and not read yet, in the order they came (a drop and a pick in one
    /// frame are both read).
    queued: std::collections::VecDeque<Queued>,
    /// A new drill's files being read, a slice a frame (a lone bundle), and their names.
    pub(super) reading: Option<(formats::Loading, Vec<String>)>,
    /// The time reading took in this frame, out of the budget fusing has.
    spent_reading: Duration,
    pub(super) error: Option<String>,
    pub(super) warnings: Vec<String>,
    pub(super) status: Option<String>,
    pub(super) pinned: Option<usize>,
    pub(super) hovered: Option<usize>,
    pub(super) commands: Vec<Command>,
    pub(super) frame: FrameStats,
    /// At most this many ingest steps a frame, whatever the time budget allows (None: the
    /// budget alone decides).
    steps_per_frame: Option<usize>,
    style_done: bool,
    /// Native: the path typed into "Open…", whether that field shows, and the folder saves go to.
    #[cfg(not(target_arch = "wasm32"))]
    pub(super) path_text: String,
    #[cfg(not(target_arch = "wasm32"))]
    pub(super) path_open: bool,
    #[cfg(not(target_arch = "wasm32"))]
    pub(super) save_dir: String,
    #[cfg(target_arch = "wasm32")]
    pub(super) picker: Option<super::web::FilePicker>,
}

impl ViewerApp {
    /// The viewer as eframe starts it: settings from storage, optionally on a drill.
    pub fn new(cc: &eframe::CreationContext<'_>, initial: Option<(String, Drill)>) -> ViewerApp {
        let settings = cc
            .storage
            .and_then(|s| eframe::get_value::<Settings>(s, Settings::KEY))
            .map(Settings::normalised)
            .unwrap_or_default();
        ViewerApp::with_settings(settings, initial)
    }

    /// The viewer with these settings (tests start here, without eframe).
    pub fn with_settings(settings: Settings, initial: Option<(String, Drill)>) -> ViewerApp {
        let time = TimeControl::new(0, settings.playback);
        let mut app = ViewerApp {
            settings,
            session: None,
            previous: None,
            loading: false,
            generation: 0,
            time,
            view: MapView::default(),
            textures: MapTextures::default(),
            snapshot: None,
            snapshot_at: None,
            intake: Intake::default(),
            queued: Default::default(),
            reading: None,
            spent_reading: Duration::ZERO,
            error: None,
            warnings: Vec::new(),
            status: None,
            pinned: None,
            hovered: None,
            commands: Vec::new(),
            frame: FrameStats::default(),
            steps_per_frame: None,
            style_done: false,
            #[cfg(not(target_arch = "wasm32"))]
            path_text: String::new(),
            #[cfg(not(target_arch = "wasm32"))]
            path_open: false,
            #[cfg(not(target_arch = "wasm32"))]
            save_dir: ".".to_string(),
            #[cfg(target_arch = "wasm32")]
            picker: None,
        };
        if let Some((name, drill)) = initial {
            app.open_drill(name, drill, Vec::new());
        }
        app
    }

    // ---- what tests and the browser test read ----

    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    pub fn session(&self) -> Option<&Session> {
        self.session.as_ref()
    }

    pub fn time(&self) -> &TimeControl {
        &self.time
    }

    /// The snapshot on screen and the method and window it belongs to.
    pub fn shown(&self) -> Option<(Method, usize, &Snapshot)> {
        self.snapshot.as_ref().map(|((_, m, k), s)| (*m, *k, s))
    }

    pub fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }

    pub fn status(&self) -> Option<&str> {
        self.status.as_deref()
    }

    /// The warnings under the toolbar: what reading the open drill's files skipped or assumed.
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// The share of a new drill's files read so far, while a bundle is read in slices.
    pub fn reading_progress(&self) -> Option<f32> {
        self.reading.as_ref().and_then(|(l, _)| l.progress())
    }

    /// The map's pan and zoom.
    pub fn view(&self) -> &MapView {
        &self.view
    }

    /// The cell whose inspector is pinned.
    pub fn pinned(&self) -> Option<usize> {
        self.pinned
    }

    /// Caps each frame's ingest, and its reading of a bundle, at `steps` steps (at least one), on
    /// top of the time budget: for tests that need a frame's work not to depend on how fast the
    /// machine is.
    pub fn limit_steps_per_frame(&mut self, steps: usize) {
        self.steps_per_frame = Some(steps.max(1));
    }

    /// Where reads of files begin, for code that reads them the way the browser does (a read
    /// that delivers its files in a later frame, or never).
    pub fn reads(&self) -> super::intake::Reads {
        self.intake.reads()
    }

    /// A new drill is being read or fused for the first time (what Cancel stops).
    pub fn loading(&self) -> bool {
        self.loading || self.reading_files()
    }

    /// Files wait to be read or are being read.
    pub(super) fn reading_files(&self) -> bool {
        !self.queued.is_empty() || self.reading.is_some()
    }

    /// Whether Cancel has something to go back to: a drill that finished loading before this
    /// one, or the open drill while new files wait to be read. Cancelling the very first drill
    /// (the sample, as the page opens) would leave nothing on screen.
    pub fn can_cancel(&self) -> bool {
        self.previous.is_some() || (!self.loading && self.session.is_some() && self.reading_files())
    }

    /// Files being read, parsed or ingested.
    pub fn busy(&self) -> bool {
        self.intake.waiting() || self.reading_files() || self.session.as_ref().is_some_and(Session::busy)
    }

    pub fn frame_stats(&self) -> FrameStats {
        self.frame
    }

    /// Pushes a command as a widget would; applied at the end of the next frame.
    pub fn push(&mut self, c: Command) {
        self.commands.push(c);
    }

    // ---- loading ----

    pub(super) fn open_drill(&mut self, name: String, drill: Drill, warnings: Vec<String>) {
        match Session::new(name, drill, warnings, self.settings.method) {
            Ok(session) => {
                let total = session.total();
                self.warnings = session.warnings.clone();
                let playback = self.time.playback();
                let old_time = std::mem::replace(&mut self.time, TimeControl::new(total, playback));
                // Cancel goes back to the last drill that finished loading; one still loading
                // is dropped.
                if let Some(old) = self.session.replace(session)
                    && !self.loading
                {
                    self.previous = Some((old, old_time));
                }
                self.loading = true;
                self.replaced();
            }
            Err(e) => self.file_failed(e),
        }
    }

    /// Reports files that could not be read or opened. The messages about the files of one
    /// request (a drop, a pick, files arriving together) are all kept, one a line: a second
    /// bad file does not hide the first. New files clear them ([`Self::clear_messages`]).
    fn file_failed(&mut self, e: String) {
        self.error = Some(match self.error.take() {
            Some(before) => format!("{before}\n{e}"),
            None => e,
        });
    }

    fn replaced(&mut self) {
        self.generation += 1;
        self.snapshot = None;
        self.textures.clear();
        self.pinned = None;
        self.hovered = None;
        self.view.fit_pending = true;
    }

    pub(super) fn cancel_load(&mut self) {
        if !self.can_cancel() {
            return;
        }
        self.queued.clear();
        self.reading = None;
        if self.loading {
            self.loading = false;
            match self.previous.take() {
                Some((mut old, time)) => {
                    // The method chosen meanwhile is fused for the drill that comes back.
                    old.request(self.settings.method);
                    self.warnings = old.warnings.clone();
                    self.session = Some(old);
                    self.time = time;
                }
                None => {
                    self.session = None;
                    self.time = TimeControl::new(0, self.time.playback());
                }
            }
            self.replaced();
        }
        self.status = Some("Loading cancelled".to_string());
    }

    fn receive(&mut self) {
        let delivered = self.intake.poll();
        if !delivered.is_empty() {
            // New files are a new request: what was said about the last ones is old news.
            self.clear_messages();
        }
        for d in delivered {
            match d {
                Delivery::Files(files) => self.queue(files),
                Delivery::Failed(e) => self.file_failed(e),
            }
        }
        // The files being read come first; the next set waits for them.
        if self.reading.is_some() {
            self.read_slices();
            return;
        }
        let Some(q) = self.queued.front_mut() else { return };
        if !q.shown {
            q.shown = true;
            return;
        }
        let Some(q) = self.queued.pop_front() else { return };
        self.parse(q.files);
    }

    /// The time the engine's work and a new drill's reading may take together in this frame.
    fn frame_budget(&self) -> Duration {
        let frame_s = if self.frame.fps > 0.0 { 1.0 / self.frame.fps } else { 0.0 };
        ingest_budget(frame_s, self.frame.ingest_ms / 1e3)
    }

    /// Reads the files of a new drill for this frame's share of time (at least one slice).
    fn read_slices(&mut self) {
        let budget = self.frame_budget();
        let Some((loading, _)) = &mut self.reading else { return };
        let start = Instant::now();
        let mut steps = 0;
        let result = loop {
            steps += 1;
            let step = loading.step(formats::bundle::STEP_BYTES);
            self.spent_reading = start.elapsed();
            match step {
                Ok(Some(loaded)) => break Ok(loaded),
                Err(e) => break Err(e),
                Ok(None) if self.spent_reading < budget && self.steps_per_frame.is_none_or(|most| steps < most) => {}
                Ok(None) => return,
            }
        };
        self.reading = None;
        match result {
            // Reading names a drill without a name of its own after its files.
            Ok(l) => self.open_drill(l.drill.config.name.clone(), l.drill, l.warnings),
            Err(e) => self.file_failed(e.to_string()),
        }
    }

    fn queue(&mut self, files: Vec<(String, Vec<u8>)>) {
        self.queued.push_back(Queued { files, shown: false });
    }

    /// Forgets the last error and status line (a new drill or new files are on their way).
    fn clear_messages(&mut self) {
        self.error = None;
        self.status = None;
    }

    /// Reads the files into a new drill, or into the open one when they only add to it.
    fn parse(&mut self, files: Vec<(String, Vec<u8>)>) {
        let names: Vec<String> = files.iter().map(|(n, _)| n.clone()).collect();
        let limits = Limits::default();
        let add = adds_to_open(&names, self.settings.add_to_open);
        match (&self.session, add) {
            (Some(s), true) => match formats::add_files(&s.drill, files, &limits) {
                Ok(l) => {
                    // The drill is the one watched, with more in it: its warnings stay (the
                    // added files' after them), and so do the window shown, the view and the
                    // pinned cell, where the site's grid is the same.
                    let (name, grid) = (s.name.clone(), s.config().grid);
                    // Those about the whole drill come again with the added files, as they now
                    // are.
                    let whole = formats::drill_warnings(&s.drill);
                    let mut warnings: Vec<String> = s.warnings.iter().filter(|w| !whole.contains(w)).cloned().collect();
                    warnings.extend(l.warnings);
                    let (k, following, view, pinned) =
                        (self.time.window(), self.time.following(), self.view.clone(), self.pinned);
                    let generation = self.generation;
                    self.open_drill(name, l.drill, warnings);
                    // Only for the drill with the files added (setting it up may fail).
                    if self.generation != generation && self.session.as_ref().is_some_and(|s| s.config().grid == grid) {
                        if !following {
                            self.time.apply(TimeCommand::FollowUntil(k));
                        }
                        self.view = view;
                        self.pinned = pinned;
                    }
                }
                Err(e) => self.file_failed(e.to_string()),
            },
            _ => {
                self.reading = Some((formats::Loading::new(files, &limits), names));
                self.read_slices();
            }
        }
    }

    // ---- the work of a frame ----

    fn work(&mut self) {
        let method = self.settings.method;
        let budget = self.frame_budget();
        let Some(s) = &mut self.session else { return };
        // Reading a new drill's files shares the frame's budget: what it took is not fused.
        let reading = std::mem::take(&mut self.spent_reading);
        let budget = budget.saturating_sub(reading);
        let start = Instant::now();
        let (mut n, mut steps) = (0, 0);
        // At least one step a frame (none when reading took the budget); then another only if
        // one more like the last fits.
        while !budget.is_zero() {
            let t = Instant::now();
            match s.step(method) {
                Work::Idle => break,
                Work::Ingested(..) => n += 1,
                Work::Part(..) => {}
            }
            steps += 1;
            if start.elapsed() + t.elapsed() >= budget || self.steps_per_frame.is_some_and(|most| steps >= most) {
                break;
            }
        }
        self.frame.ingested = n;
        if self.loading && s.complete(method) {
            self.loading = false;
            self.previous = None;
        }
        self.time.set_available(s.available());
    }

    /// The method and window to show: the selected method once it has reached the window,
    /// meanwhile the one already on screen.
    pub(super) fn source(&self) -> Option<(Method, usize)> {
        let s = self.session.as_ref()?;
        let k = self.time.window();
        let selected = self.settings.method;
        if s.done(selected) > k {
            return Some((selected, k));
        }
        if let Some(((_, m, _), _)) = &self.snapshot
            && s.done(*m) > k
        {
            return Some((*m, k));
        }
        s.runs().find(|(_, r)| r.engine.len() > k).map(|(m, _)| (m, k))
    }

    fn refresh_snapshot(&mut self) {
        let Some((m, k)) = self.source() else {
            if self.session.is_none() {
                self.snapshot = None;
            }
            return;
        };
        let key = (self.generation, m, k);
        if self.snapshot.as_ref().is_some_and(|(have, _)| *have == key) {
            return;
        }
        let following = self.time.following() && self.session.as_ref().is_some_and(Session::busy);
        if following
            && self.snapshot.is_some()
            && self.snapshot_at.is_some_and(|t| t.elapsed().as_secs_f64() < FOLLOW_REFRESH_S)
        {
            return;
        }
        let Some(snap) = self.session.as_ref().and_then(|s| s.snapshot(m, k)) else { return };
        self.snapshot = Some((key, snap));
        self.snapshot_at = Some(Instant::now());
    }

    fn refresh_textures(&mut self, ctx: &egui::Context) {
        let (Some((key, snap)), Some(session)) = (&self.snapshot, &self.session) else { return };
        let truth = session.truth();
        for l in self.settings.layers.iter().filter(|l| l.visible) {
            self.textures.update(ctx, l.kind, *key, snap, truth);
        }
    }

    fn keys(&mut self, ctx: &egui::Context) {
        if ctx.egui_wants_keyboard_input() {
            return;
        }
        use egui::{Key, Modifiers};
        let bindings = [
            (Key::Space, TimeCommand::TogglePlay),
            (Key::ArrowLeft, TimeCommand::Step(-1)),
            (Key::ArrowRight, TimeCommand::Step(1)),
            (Key::Home, TimeCommand::Start),
            (Key::End, TimeCommand::End),
        ];
        for (key, c) in bindings {
            if ctx.input_mut(|i| i.consume_key(Modifiers::NONE, key)) {
                self.commands.push(Command::Time(c));
            }
        }
    }

    fn touch_style(&mut self, ctx: &egui::Context) {
        if self.style_done {
            return;
        }
        self.style_done = true;
        ctx.set_theme(egui::Theme::Light);
        ctx.all_styles_mut(|s| {
            // Touch targets of at least 40 logical pixels.
            s.spacing.interact_size = egui::vec2(40.0, 40.0);
            s.spacing.button_padding = egui::vec2(10.0, 6.0);
            s.spacing.item_spacing = egui::vec2(8.0, 6.0);
            s.spacing.icon_width = 22.0;
            s.spacing.icon_width_inner = 12.0;
            s.spacing.slider_rail_height = 8.0;
            // A panel's edge takes a finger 24 px wide to resize it (egui's 6 px is a mouse's).
            s.interaction.resize_grab_radius_side = 12.0;
            // Corners rounded by 4 px, not egui's 6: egui draws an arc whose radius, after
            // feathering, is up to 4.5 px with 5 points and a larger one with 9 (so 5 px is no
            // better than 6), and a button is 58 triangles instead of 106, which a browser
            // drawing in software pays for every frame (docs/performance.md).
            let w = &mut s.visuals.widgets;
            for state in [&mut w.noninteractive, &mut w.inactive, &mut w.hovered, &mut w.active, &mut w.open] {
                state.corner_radius = state.corner_radius.at_most(4);
            }
        });
    }

    /// One frame of the viewer inside `ui` (the whole window).
    pub fn show_ui(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        self.touch_style(&ctx);
        let dt = ctx.input(|i| i.unstable_dt).clamp(1e-4, 1.0);
        self.frame.frames += 1;
        self.frame.fps = if self.frame.fps == 0.0 { 1.0 / dt } else { 0.9 * self.frame.fps + 0.1 / dt };
        let dropped = ctx.input(|i| i.raw.dropped_files.clone());
        self.intake.take_dropped(&ctx, dropped);
        self.receive();
        let started = Instant::now();
        self.work();
        let ingested = Instant::now();
        let window_s = self.session.as_ref().map_or(1.0, |s| s.config().window.window_s);
        let stable_dt = ctx.input(|i| i.stable_dt) as f64;
        self.time.tick(stable_dt, window_s);
        self.keys(&ctx);
        self.refresh_snapshot();
        self.refresh_textures(&ctx);
        super::layout::frame_ui(self, ui);
        let commands = std::mem::take(&mut self.commands);
        for c in commands {
            self.apply(&ctx, c);
        }
        let smooth = |old: f32, new: f32| if old == 0.0 { new } else { 0.9 * old + 0.1 * new };
        let ms = |d: Duration| d.as_secs_f32() * 1000.0;
        self.frame.ingest_ms = smooth(self.frame.ingest_ms, ms(ingested - started));
        self.frame.ui_ms = smooth(self.frame.ui_ms, ms(ingested.elapsed()));
        if self.busy() || self.time.playing() {
            ctx.request_repaint();
        }
    }

    fn apply(&mut self, ctx: &egui::Context, c: Command) {
        match c {
            Command::Time(t) => self.time.apply(t),
            Command::SelectMethod(m) => {
                self.settings.method = m;
                if let Some(s) = &mut self.session {
                    s.request(m);
                }
            }
            Command::SetVisible(kind, on) => {
                if let Some(l) = self.settings.layers.iter_mut().find(|l| l.kind == kind) {
                    l.visible = on;
                }
            }
            Command::SetOpacity(kind, o) => {
                if let Some(l) = self.settings.layers.iter_mut().find(|l| l.kind == kind) {
                    l.opacity = if o.is_finite() { o.clamp(0.0, 1.0) } else { 1.0 };
                }
            }
            Command::MoveLayer(kind, d) => {
                let layers = &mut self.settings.layers;
                if let Some(i) = layers.iter().position(|l| l.kind == kind) {
                    let j = (i as i64 + d as i64).clamp(0, layers.len() as i64 - 1) as usize;
                    layers.swap(i, j);
                }
            }
            Command::SetOverlays(o) => self.settings.overlays = o,
            Command::Pin(cell) => self.pinned = cell,
            Command::FitToSite => self.view.fit_pending = true,
            Command::ShowLayers(on) => self.settings.show_layers = on,
            Command::ShowDetails(on) => self.settings.show_details = on,
            Command::SetTab(t) => self.settings.tab = t,
            Command::SetAddToOpen(on) => self.settings.add_to_open = on,
            Command::OpenPicker => self.open_picker(ctx),
            Command::OpenPath(p) => self.open_path(&p),
            Command::OpenFiles(files) => {
                self.clear_messages();
                self.queue(files);
            }
            Command::OpenSample => match super::sample_drill() {
                Some((name, drill)) => {
                    self.clear_messages();
                    self.open_drill(name, drill, Vec::new());
                }
                None => self.error = Some("the embedded sample drill cannot be read".to_string()),
            },
            Command::CancelLoad => self.cancel_load(),
            Command::StopReading => {
                // Its failure comes in the next frame's poll, in its turn.
                if self.intake.stop_current() {
                    ctx.request_repaint();
                }
            }
            Command::DismissError => self.error = None,
            Command::DismissWarnings => self.warnings.clear(),
            Command::Save(kind) => self.status = Some(super::save::save(self, kind)),
        }
    }

    #[cfg(target_arch = "wasm32")]
    fn open_picker(&mut self, ctx: &egui::Context) {
        if self.picker.is_none() {
            match super::web::FilePicker::new(ctx, self.intake.reads()) {
                Ok(p) => self.picker = Some(p),
                Err(e) => self.error = Some(format!("cannot open the file picker: {e}")),
            }
        }
        if let Some(p) = &self.picker {
            p.open();
        }
    }

    #[cfg(not(target_arch = "wasm32"))]
    fn open_picker(&mut self, _ctx: &egui::Context) {
        self.path_open = !self.path_open;
    }

    #[cfg(not(target_arch = "wasm32"))]
    fn open_path(&mut self, path: &str) {
        if path.trim().is_empty() {
            self.error = Some("type the path of a drill folder, a .zip, a .rmap or a log".to_string());
            return;
        }
        self.path_open = false;
        self.intake.read_path(path);
    }

    #[cfg(target_arch = "wasm32")]
    fn open_path(&mut self, path: &str) {
        self.error = Some(format!("{path}: a browser page cannot read paths; use Open… or drop the files"));
    }
}

impl eframe::App for ViewerApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.show_ui(ui);
    }

    /// The panels' colour: they are drawn without a fill of their own (`layout::panel_frame`).
    fn clear_color(&self, visuals: &egui::Visuals) -> [f32; 4] {
        visuals.panel_fill.to_normalized_gamma_f32()
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        let mut s = self.settings.clone();
        s.playback = self.time.playback();
        eframe::set_value(storage, Settings::KEY, &s);
    }

    #[cfg(target_arch = "wasm32")]
    fn as_any_mut(&mut self) -> Option<&mut dyn std::any::Any> {
        Some(&mut *self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fusing_gets_what_the_rest_of_a_frame_leaves() {
        let ms = |ms: f32| ms / 1e3;
        let close = |d: Duration, ms: f64| (d.as_secs_f64() * 1e3 - ms).abs() < 0.01;
        // A 60 Hz display with 8 ms of fusing: 8 ms (at most); frames of 33 ms with 10 ms of
        // fusing: 27.8 ms less the rest's 23.3.
        assert_eq!(ingest_budget(1.0 / 60.0, ms(8.0)), FRAME_BUDGET);
        assert!(close(ingest_budget(1.0 / 30.0, ms(10.0)), 1000.0 / 36.0 - (1000.0 / 30.0 - 10.0)));
        // Frames of 26 ms without fusing: 1.8 ms are left; of 27.8 ms or more, the least.
        assert!(close(ingest_budget(ms(32.0), ms(6.0)), 1000.0 / 36.0 - 26.0));
        assert_eq!(ingest_budget(ms(34.0), ms(6.0)), LEAST_BUDGET);
        assert_eq!(ingest_budget(ms(40.0), ms(7.0)), LEAST_BUDGET);
        assert_eq!(ingest_budget(ms(66.0), ms(2.0)), LEAST_BUDGET);
        // The rest alone slower than 15 fps: a sixth of the frame, at most 30 ms.
        assert!(close(ingest_budget(ms(75.0), ms(1.0)), 12.5));
        assert!(close(ingest_budget(0.15, ms(20.0)), 25.0));
        assert_eq!(ingest_budget(0.2, ms(30.0)), SLOW_FRAME_BUDGET);
        // No frames yet, or nothing measurable.
        assert_eq!(ingest_budget(0.0, 0.0), FRAME_BUDGET);
        assert_eq!(ingest_budget(f32::NAN, 0.0), FRAME_BUDGET);
    }
}
