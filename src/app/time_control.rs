//! The viewer's clock over the time windows of Section III-C: which window is shown, whether it
//! plays, how fast, whether it loops, and whether it follows the newest window while the engine
//! is still ingesting. A plain struct with no UI, changed only through [`TimeCommand`]s and
//! [`TimeControl::tick`], so that every widget and key binding goes through one place.

use serde::{Deserialize, Serialize};

/// Playback speeds offered, in drill seconds per wall-clock second.
pub const SPEEDS: [f64; 8] = [0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0];

/// The default speed: the standard 600 s drill plays in 75 s.
pub const DEFAULT_SPEED: f64 = 8.0;

/// Frames longer than this (a hidden tab, a debugger) do not make playback jump.
const MAX_TICK_S: f64 = 0.25;

/// What a widget or a key asks the clock to do.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TimeCommand {
    Play,
    Pause,
    TogglePlay,
    /// Show this window (clamped to what exists); playback goes on if it was on.
    Seek(usize),
    /// Move by this many windows and pause.
    Step(i64),
    /// Jump to the first window.
    Start,
    /// Jump to the newest window and follow it while windows are added.
    End,
    /// Follow the newest window until window k is there, then stay on it: a drill fused again
    /// after files were added to it comes back to where it was watched.
    FollowUntil(usize),
    SetSpeed(f64),
    SetLoop(bool),
}

/// Speed and loop survive a reload of the page; the rest belongs to the open drill.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PlaybackSettings {
    pub speed: f64,
    pub looping: bool,
}

impl Default for PlaybackSettings {
    fn default() -> Self {
        PlaybackSettings { speed: DEFAULT_SPEED, looping: false }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct TimeControl {
    window: usize,
    /// Windows that can be shown (ingested so far).
    available: usize,
    /// Windows in the drill.
    total: usize,
    playing: bool,
    speed: f64,
    looping: bool,
    follow: bool,
    /// Where following stops ([`TimeCommand::FollowUntil`]).
    follow_until: Option<usize>,
    /// The fraction of a window that playback has accumulated.
    carry: f64,
}

impl TimeControl {
    /// A clock over `total` windows, none available yet, following the newest.
    pub fn new(total: usize, playback: PlaybackSettings) -> TimeControl {
        let mut t = TimeControl {
            window: 0,
            available: 0,
            total,
            playing: false,
            speed: DEFAULT_SPEED,
            looping: playback.looping,
            follow: true,
            follow_until: None,
            carry: 0.0,
        };
        t.apply(TimeCommand::SetSpeed(playback.speed));
        t
    }

    pub fn window(&self) -> usize {
        self.window
    }

    pub fn available(&self) -> usize {
        self.available
    }

    pub fn total(&self) -> usize {
        self.total
    }

    pub fn playing(&self) -> bool {
        self.playing
    }

    pub fn speed(&self) -> f64 {
        self.speed
    }

    pub fn looping(&self) -> bool {
        self.looping
    }

    /// Whether the clock moves to each new window as the engine adds it.
    pub fn following(&self) -> bool {
        self.follow
    }

    pub fn playback(&self) -> PlaybackSettings {
        PlaybackSettings { speed: self.speed, looping: self.looping }
    }

    fn last(&self) -> usize {
        self.available.saturating_sub(1)
    }

    /// Tells the clock how many windows exist now.
    pub fn set_available(&mut self, available: usize) {
        self.available = available.min(self.total);
        if self.follow {
            self.window = self.last();
            if let Some(k) = self.follow_until
                && self.window >= k
            {
                self.window = k;
                self.follow = false;
                self.follow_until = None;
            }
        }
        self.window = self.window.min(self.last());
    }

    pub fn apply(&mut self, command: TimeCommand) {
        // Any other command is the user's: the clock goes where it says.
        if !matches!(command, TimeCommand::FollowUntil(_) | TimeCommand::SetSpeed(_) | TimeCommand::SetLoop(_)) {
            self.follow_until = None;
        }
        match command {
            TimeCommand::Play => {
                if !self.looping && self.window >= self.total.saturating_sub(1) {
                    self.window = 0;
                }
                self.playing = self.available > 0;
                self.follow = false;
                self.carry = 0.0;
            }
            TimeCommand::Pause => self.playing = false,
            TimeCommand::TogglePlay => self.apply(if self.playing { TimeCommand::Pause } else { TimeCommand::Play }),
            TimeCommand::Seek(k) => {
                self.window = k.min(self.last());
                self.follow = false;
                self.carry = 0.0;
            }
            TimeCommand::Step(d) => {
                self.playing = false;
                let k = if d < 0 {
                    self.window.saturating_sub(d.unsigned_abs() as usize)
                } else {
                    self.window.saturating_add(d as usize)
                };
                self.apply(TimeCommand::Seek(k));
            }
            TimeCommand::Start => self.apply(TimeCommand::Seek(0)),
            TimeCommand::End => {
                self.playing = false;
                self.window = self.last();
                self.follow = true;
            }
            TimeCommand::SetSpeed(s) => {
                if s.is_finite() {
                    self.speed = s.clamp(SPEEDS[0], SPEEDS[SPEEDS.len() - 1]);
                }
            }
            TimeCommand::SetLoop(on) => self.looping = on,
            TimeCommand::FollowUntil(k) => {
                self.follow = true;
                self.follow_until = Some(k);
                self.set_available(self.available);
            }
        }
    }

    /// Advances playback by `dt_s` of wall-clock time over windows of `window_s`; true when
    /// the shown window changed.
    pub fn tick(&mut self, dt_s: f64, window_s: f64) -> bool {
        if !self.playing || self.available == 0 {
            return false;
        }
        let dt = if dt_s.is_finite() { dt_s.clamp(0.0, MAX_TICK_S) } else { 0.0 };
        let window_s = if window_s.is_finite() && window_s > 0.0 { window_s } else { 1.0 };
        self.carry += dt * self.speed / window_s;
        let steps = self.carry.floor();
        if steps < 1.0 {
            return false;
        }
        self.carry -= steps;
        let before = self.window;
        let next = self.window.saturating_add(steps as usize);
        if next <= self.last() {
            self.window = next;
        } else if self.available < self.total {
            // Still ingesting: wait at the newest window.
            self.window = self.last();
            self.carry = 0.0;
        } else if self.looping {
            self.window = next % self.available;
        } else {
            self.window = self.last();
            self.playing = false;
        }
        self.window != before
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ready(total: usize) -> TimeControl {
        let mut t = TimeControl::new(total, PlaybackSettings { speed: 1.0, looping: false });
        t.set_available(total);
        t
    }

    #[test]
    fn follows_a_refusing_drill_back_to_where_it_was() {
        let mut t = TimeControl::new(600, PlaybackSettings::default());
        t.apply(TimeCommand::FollowUntil(300));
        t.set_available(10);
        assert_eq!((t.window(), t.following()), (9, true));
        t.set_available(400);
        assert_eq!((t.window(), t.following()), (300, false));
        t.set_available(600);
        assert_eq!(t.window(), 300);
        // Moving meanwhile is the user's choice: following stops where it is told.
        t.apply(TimeCommand::FollowUntil(500));
        let mut t2 = TimeControl::new(600, PlaybackSettings::default());
        t2.apply(TimeCommand::FollowUntil(500));
        t2.set_available(100);
        t2.apply(TimeCommand::End);
        t2.set_available(600);
        assert_eq!((t2.window(), t2.following()), (599, true));
        // Already there: it stops at once.
        assert_eq!((t.window(), t.following()), (500, false));
    }

    #[test]
    fn follows_ingest_until_the_user_moves() {
        let mut t = TimeControl::new(600, PlaybackSettings::default());
        t.set_available(10);
        assert_eq!(t.window(), 9);
        t.set_available(50);
        assert_eq!(t.window(), 49);
        t.apply(TimeCommand::Seek(20));
        t.set_available(80);
        assert_eq!((t.window(), t.following()), (20, false));
        t.apply(TimeCommand::End);
        t.set_available(90);
        assert_eq!((t.window(), t.following()), (89, true));
    }

    #[test]
    fn playback_advances_speed_windows_per_second() {
        let mut t = ready(600);
        t.apply(TimeCommand::Seek(100));
        t.apply(TimeCommand::SetSpeed(8.0));
        t.apply(TimeCommand::Play);
        // 8x over 1 s windows: 0.25 s → 2 windows; ten 0.05 s frames → 4 more.
        assert!(t.tick(0.25, 1.0));
        assert_eq!(t.window(), 102);
        for _ in 0..10 {
            t.tick(0.05, 1.0);
        }
        assert_eq!(t.window(), 106);
        // Half-second windows go twice as fast.
        t.tick(0.25, 0.5);
        assert_eq!(t.window(), 110);
    }

    #[test]
    fn stops_at_the_end_or_loops() {
        let mut t = ready(10);
        t.apply(TimeCommand::SetSpeed(64.0));
        t.apply(TimeCommand::Seek(8));
        t.apply(TimeCommand::Play);
        t.tick(0.25, 1.0); // 16 windows ahead of 8 → the end, stopped
        assert_eq!((t.window(), t.playing()), (9, false));
        // Play at the end restarts from the first window.
        t.apply(TimeCommand::Play);
        assert_eq!(t.window(), 0);
        t.apply(TimeCommand::SetLoop(true));
        t.apply(TimeCommand::Seek(8));
        t.tick(0.25, 1.0); // (8 + 16) mod 10 = 4
        assert_eq!((t.window(), t.playing()), (4, true));
    }

    #[test]
    fn waits_for_windows_that_are_still_ingesting() {
        let mut t = TimeControl::new(600, PlaybackSettings { speed: 64.0, looping: true });
        t.set_available(30);
        t.apply(TimeCommand::Start);
        t.apply(TimeCommand::Play);
        t.tick(0.25, 1.0);
        t.tick(0.25, 1.0);
        assert_eq!((t.window(), t.playing()), (29, true));
        t.set_available(100);
        t.tick(0.25, 1.0);
        assert_eq!(t.window(), 45);
    }

    #[test]
    fn steps_pause_and_clamp() {
        let mut t = ready(5);
        t.apply(TimeCommand::Play);
        t.apply(TimeCommand::Step(1));
        assert_eq!((t.window(), t.playing()), (1, false));
        t.apply(TimeCommand::Step(-3));
        assert_eq!(t.window(), 0);
        t.apply(TimeCommand::Step(10));
        assert_eq!(t.window(), 4);
        t.apply(TimeCommand::Seek(usize::MAX));
        assert_eq!(t.window(), 4);
        t.apply(TimeCommand::SetSpeed(1000.0));
        assert_eq!(t.speed(), 64.0);
        t.apply(TimeCommand::SetSpeed(f64::NAN));
        assert_eq!(t.speed(), 64.0);
    }

    #[test]
    fn an_empty_drill_never_plays() {
        let mut t = TimeControl::new(0, PlaybackSettings::default());
        t.set_available(0);
        t.apply(TimeCommand::Play);
        assert!(!t.playing());
        assert!(!t.tick(1.0, 1.0));
        assert_eq!(t.window(), 0);
    }
}
