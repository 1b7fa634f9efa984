//! The map view: the stacked layer images of the shown window (one texel per cell, drawn with
//! nearest-neighbour sampling so cells stay crisp at every zoom), the overlays, a scale bar in
//! metres and a north arrow. Drag (or one finger) pans, the wheel or a pinch zooms about the
//! pointer, a tap pins the inspector on a cell. Textures are uploaded only when the image they
//! show changes, by reusing each layer's [`TextureHandle`].

use super::layers::{LayerKind, LayerSetting, Legend, layer_image};
use super::overlays::{OverlayData, OverlaySettings, draw_overlays};
use crate::engine::{CellClass, GridSpec, Method, Snapshot};
use egui::{
    Align2, Color32, ColorImage, FontId, Pos2, Rect, Sense, Shape, Stroke, TextureHandle, TextureOptions, vec2,
};
use std::collections::BTreeMap;

const MIN_PX_PER_M: f32 = 0.02;
const MAX_PX_PER_M: f32 = 400.0;

/// Where a world point (metres, y north) lands on the screen, and back.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScreenFromWorld {
    pub rect: Rect,
    pub center: [f64; 2],
    pub px_per_m: f32,
}

impl ScreenFromWorld {
    pub fn pos(&self, xy: [f64; 2]) -> Pos2 {
        let s = self.px_per_m as f64;
        let c = self.rect.center();
        Pos2::new(c.x + ((xy[0] - self.center[0]) * s) as f32, c.y - ((xy[1] - self.center[1]) * s) as f32)
    }

    pub fn world(&self, p: Pos2) -> [f64; 2] {
        let s = self.px_per_m.max(MIN_PX_PER_M) as f64;
        let c = self.rect.center();
        [self.center[0] + (p.x - c.x) as f64 / s, self.center[1] - (p.y - c.y) as f64 / s]
    }
}

/// Pan and zoom; not persisted (each drill opens fitted to its site).
#[derive(Clone, Debug, PartialEq)]
pub struct MapView {
    pub center: [f64; 2],
    pub px_per_m: f32,
    /// Set to fit the site at the next frame (a new drill, or "Fit").
    pub fit_pending: bool,
}

impl Default for MapView {
    fn default() -> Self {
        MapView { center: [0.0, 0.0], px_per_m: 4.0, fit_pending: true }
    }
}

impl MapView {
    pub fn fit(&mut self, grid: &GridSpec, rect: Rect) {
        let b = grid.bounds();
        let (w, h) = (b.width_m().max(1e-3), b.height_m().max(1e-3));
        let s = ((rect.width() as f64 / w).min(rect.height() as f64 / h) * 0.95) as f32;
        self.px_per_m = s.clamp(MIN_PX_PER_M, MAX_PX_PER_M);
        self.center = [(b.min_x + b.max_x) / 2.0, (b.min_y + b.max_y) / 2.0];
        self.fit_pending = false;
    }

    /// Zooms by `factor`, keeping the world point under `anchor` where it is.
    fn zoom_about(&mut self, rect: Rect, anchor: Pos2, factor: f32) {
        let before = ScreenFromWorld { rect, center: self.center, px_per_m: self.px_per_m }.world(anchor);
        self.px_per_m = (self.px_per_m * factor).clamp(MIN_PX_PER_M, MAX_PX_PER_M);
        let after = ScreenFromWorld { rect, center: self.center, px_per_m: self.px_per_m }.world(anchor);
        self.center = [self.center[0] + before[0] - after[0], self.center[1] + before[1] - after[1]];
    }
}

/// What an uploaded texture shows: the drill (generation), the method, the window.
pub type ImageKey = (u64, Method, usize);

struct Slot {
    handle: TextureHandle,
    key: ImageKey,
    legend: Legend,
    /// Every pixel opaque: drawn at full opacity, the image hides what is under it.
    opaque: bool,
}

/// One texture per layer kind that has been shown.
#[derive(Default)]
pub struct MapTextures {
    slots: BTreeMap<LayerKind, Slot>,
    /// Textures uploaded since start (what the frame-rate budget pays for).
    pub uploads: u64,
}

/// Nearest-neighbour shrinking of an image wider or taller than the GPU allows.
fn fit_to_side(image: ColorImage, max_side: usize) -> ColorImage {
    let [w, h] = image.size;
    let max_side = max_side.max(64);
    if w <= max_side && h <= max_side {
        return image;
    }
    let step = w.max(h).div_ceil(max_side);
    let (nw, nh) = (w.div_ceil(step), h.div_ceil(step));
    let mut pixels = Vec::with_capacity(nw * nh);
    for y in 0..nh {
        for x in 0..nw {
            pixels.push(image.pixels.get((y * step) * w + x * step).copied().unwrap_or(Color32::TRANSPARENT));
        }
    }
    ColorImage::new([nw, nh], pixels)
}

impl std::fmt::Debug for MapTextures {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MapTextures")
            .field("layers", &self.slots.keys().collect::<Vec<_>>())
            .field("uploads", &self.uploads)
            .finish()
    }
}

impl MapTextures {
    /// Makes the texture of `kind` show `snap`, uploading only when the key changed.
    pub fn update(
        &mut self,
        ctx: &egui::Context,
        kind: LayerKind,
        key: ImageKey,
        snap: &Snapshot,
        truth: Option<&[CellClass]>,
    ) {
        if self.slots.get(&kind).is_some_and(|s| s.key == key) {
            return;
        }
        let Some((image, legend)) = layer_image(kind, snap, truth) else {
            self.slots.remove(&kind);
            return;
        };
        let image = fit_to_side(image, ctx.input(|i| i.max_texture_side));
        let opaque = image.pixels.iter().all(|p| p.a() == u8::MAX);
        self.uploads += 1;
        match self.slots.get_mut(&kind) {
            Some(slot) => {
                slot.handle.set(image, TextureOptions::NEAREST);
                slot.key = key;
                slot.legend = legend;
                slot.opaque = opaque;
            }
            None => {
                let handle = ctx.load_texture(format!("layer {}", kind.label()), image, TextureOptions::NEAREST);
                self.slots.insert(kind, Slot { handle, key, legend, opaque });
            }
        }
    }

    pub fn legend(&self, kind: LayerKind) -> Option<&Legend> {
        self.slots.get(&kind).map(|s| &s.legend)
    }

    pub fn clear(&mut self) {
        self.slots.clear();
    }
}

/// What the map view reports back to the viewer.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MapResponse {
    pub hovered_cell: Option<usize>,
    pub tapped_cell: Option<usize>,
    /// A tap outside the grid.
    pub tapped_outside: bool,
}

/// A round length for the scale bar: 1, 2 or 5 × 10ⁿ metres.
pub fn nice_length_m(target_m: f64) -> f64 {
    if !(target_m.is_finite() && target_m > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(target_m.log10().floor());
    [1.0, 2.0, 5.0, 10.0].into_iter().map(|f| f * p).rfind(|&l| l <= target_m).unwrap_or(p)
}

fn scale_bar(painter: &egui::Painter, rect: Rect, px_per_m: f32) {
    let len_m = nice_length_m(120.0 / px_per_m as f64);
    let len_px = (len_m * px_per_m as f64) as f32;
    let left = rect.left_bottom() + vec2(16.0, -18.0);
    let right = left + vec2(len_px, 0.0);
    let bg = Rect::from_min_max(left + vec2(-8.0, -24.0), right + vec2(8.0, 8.0));
    painter.rect_filled(bg, 4.0, Color32::from_white_alpha(200));
    let stroke = Stroke::new(2.0, Color32::BLACK);
    painter.line_segment([left, right], stroke);
    painter.line_segment([left, left + vec2(0.0, -6.0)], stroke);
    painter.line_segment([right, right + vec2(0.0, -6.0)], stroke);
    let text = if len_m >= 1000.0 { format!("{} km", len_m / 1000.0) } else { format!("{len_m} m") };
    painter.text(
        left + vec2(len_px / 2.0, -6.0),
        Align2::CENTER_BOTTOM,
        text,
        FontId::proportional(13.0),
        Color32::BLACK,
    );
}

fn north_arrow(painter: &egui::Painter, rect: Rect) {
    let c = rect.right_top() + vec2(-30.0, 44.0);
    painter.circle_filled(c, 20.0, Color32::from_white_alpha(200));
    let tip = c + vec2(0.0, -14.0);
    let points = vec![tip, c + vec2(7.0, 10.0), c + vec2(0.0, 5.0), c + vec2(-7.0, 10.0)];
    painter.add(Shape::convex_polygon(points, Color32::from_gray(30), Stroke::NONE));
    painter.text(c + vec2(0.0, -16.0), Align2::CENTER_BOTTOM, "N", FontId::proportional(13.0), Color32::BLACK);
}

const MAP_BACKGROUND: Color32 = Color32::from_rgb(214, 218, 222);

/// The map's background in `rect` as one mesh (not feathered, so its pieces meet without a
/// seam): all of `rect`, or, when `hidden` (a part of it that an opaque image covers) is
/// given, the bands of `rect` around that part. A software renderer pays for every pixel
/// filled, and the map image covers most of the map.
fn background(rect: Rect, hidden: Option<Rect>) -> Shape {
    let mut mesh = egui::Mesh::default();
    match hidden.map(|h| h.intersect(rect)).filter(|h| h.is_positive()) {
        None => mesh.add_colored_rect(rect, MAP_BACKGROUND),
        Some(h) => {
            let (l, r, t, b) = (rect.left(), rect.right(), rect.top(), rect.bottom());
            let bands = [
                Rect::from_min_max(Pos2::new(l, t), Pos2::new(r, h.top())),
                Rect::from_min_max(Pos2::new(l, h.bottom()), Pos2::new(r, b)),
                Rect::from_min_max(Pos2::new(l, h.top()), Pos2::new(h.left(), h.bottom())),
                Rect::from_min_max(Pos2::new(h.right(), h.top()), Pos2::new(r, h.bottom())),
            ];
            for band in bands.into_iter().filter(|b| b.is_positive()) {
                mesh.add_colored_rect(band, MAP_BACKGROUND);
            }
        }
    }
    Shape::mesh(mesh)
}

/// The map: layers in `layers` order with their opacity, then the overlays.
#[allow(clippy::too_many_arguments)]
pub fn map_ui(
    ui: &mut egui::Ui,
    view: &mut MapView,
    textures: &MapTextures,
    layers: &[LayerSetting],
    grid: Option<&GridSpec>,
    overlay: Option<&OverlayData<'_>>,
    overlay_settings: &OverlaySettings,
    pinned: Option<usize>,
) -> MapResponse {
    let (rect, response) = ui.allocate_exact_size(ui.available_size(), Sense::click_and_drag());
    response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Image, true, "Map"));
    let painter = ui.painter_at(rect);
    let mut out = MapResponse::default();
    let Some(grid) = grid else {
        painter.add(background(rect, None));
        painter.text(
            rect.center(),
            Align2::CENTER_CENTER,
            "No drill open",
            FontId::proportional(18.0),
            Color32::DARK_GRAY,
        );
        return out;
    };
    if view.fit_pending && rect.width() > 1.0 && rect.height() > 1.0 {
        view.fit(grid, rect);
    }
    // One finger or the mouse drags the map; two fingers move it with the point between them
    // (the browser also reports the first finger as a drag, which would move it twice).
    let touch = ui.input(|i| i.multi_touch());
    let on_map = response.hovered() || response.dragged();
    let d = match touch {
        Some(t) if on_map => t.translation_delta,
        None if response.dragged() => response.drag_delta(),
        _ => egui::Vec2::ZERO,
    };
    if d != egui::Vec2::ZERO {
        let s = view.px_per_m.max(MIN_PX_PER_M) as f64;
        view.center = [view.center[0] - d.x as f64 / s, view.center[1] + d.y as f64 / s];
    }
    if response.hovered() || response.dragged() {
        // A pinch zooms about the point between the fingers, a wheel about the pointer.
        let (zoom, scroll, pointer) = ui.input(|i| {
            let about = i.multi_touch().map(|t| t.center_pos).or(i.pointer.hover_pos());
            (i.zoom_delta(), i.smooth_scroll_delta.y, about)
        });
        let factor = zoom * (scroll * 0.002).exp();
        if (factor - 1.0).abs() > 1e-4 {
            view.zoom_about(rect, pointer.unwrap_or(rect.center()), factor);
        }
    }
    let tf = ScreenFromWorld { rect, center: view.center, px_per_m: view.px_per_m };
    let b = grid.bounds();
    let image_rect = Rect::from_two_pos(tf.pos([b.min_x, b.max_y]), tf.pos([b.max_x, b.min_y]));
    let uv = Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0));
    let bottom = layers.iter().filter(|l| l.visible).find_map(|l| textures.slots.get(&l.kind).map(|s| (l, s)));
    let hides = bottom.is_some_and(|(l, s)| s.opaque && l.opacity >= 1.0);
    painter.add(background(rect, hides.then_some(image_rect)));
    for l in layers.iter().filter(|l| l.visible) {
        if let Some(slot) = textures.slots.get(&l.kind) {
            painter.image(slot.handle.id(), image_rect, uv, Color32::WHITE.gamma_multiply(l.opacity));
        }
    }
    painter.rect_stroke(image_rect, 0.0, Stroke::new(1.0, Color32::from_gray(120)), egui::StrokeKind::Outside);
    if let Some(data) = overlay {
        draw_overlays(&painter, &tf, data, overlay_settings);
    }
    let cell_rect = |index: usize| {
        let (cx, cy) = grid.coords(index);
        let c = grid.world_from_cell(cx, cy);
        let h = grid.cell_m / 2.0;
        Rect::from_two_pos(tf.pos([c[0] - h, c[1] + h]), tf.pos([c[0] + h, c[1] - h]))
    };
    if let Some(p) = response.hover_pos() {
        out.hovered_cell = grid.index_at(tf.world(p));
        if let Some(i) = out.hovered_cell {
            painter.rect_stroke(
                cell_rect(i).expand(1.0),
                0.0,
                Stroke::new(1.0, Color32::BLACK),
                egui::StrokeKind::Outside,
            );
        }
    }
    if let Some(i) = pinned.filter(|&i| i < grid.len()) {
        painter.rect_stroke(
            cell_rect(i).expand(2.0),
            0.0,
            Stroke::new(2.5, Color32::from_rgb(255, 0, 160)),
            egui::StrokeKind::Outside,
        );
    }
    if response.clicked()
        && let Some(p) = response.interact_pointer_pos()
    {
        out.tapped_cell = grid.index_at(tf.world(p));
        out.tapped_outside = out.tapped_cell.is_none();
    }
    scale_bar(&painter, rect, view.px_per_m);
    north_arrow(&painter, rect);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scale_bar_lengths_are_round() {
        assert_eq!(nice_length_m(120.0), 100.0);
        assert_eq!(nice_length_m(30.0), 20.0);
        assert_eq!(nice_length_m(7.5), 5.0);
        assert_eq!(nice_length_m(0.3), 0.2);
        assert_eq!(nice_length_m(f64::NAN), 1.0);
    }

    #[test]
    fn screen_and_world_round_trip_with_north_up() {
        let tf = ScreenFromWorld {
            rect: Rect::from_min_size(Pos2::ZERO, vec2(200.0, 100.0)),
            center: [10.0, 20.0],
            px_per_m: 4.0,
        };
        assert_eq!(tf.pos([10.0, 20.0]), Pos2::new(100.0, 50.0));
        // North (larger y) is up the screen (smaller screen y).
        assert_eq!(tf.pos([10.0, 21.0]), Pos2::new(100.0, 46.0));
        let w = tf.world(Pos2::new(140.0, 10.0));
        assert_eq!(w, [20.0, 30.0]);
    }

    #[test]
    fn zoom_keeps_the_anchor_still() {
        let rect = Rect::from_min_size(Pos2::ZERO, vec2(200.0, 100.0));
        let mut v = MapView { center: [0.0, 0.0], px_per_m: 2.0, fit_pending: false };
        let anchor = Pos2::new(150.0, 20.0);
        let before = ScreenFromWorld { rect, center: v.center, px_per_m: v.px_per_m }.world(anchor);
        v.zoom_about(rect, anchor, 3.0);
        let after = ScreenFromWorld { rect, center: v.center, px_per_m: v.px_per_m }.world(anchor);
        assert!((before[0] - after[0]).abs() < 1e-9 && (before[1] - after[1]).abs() < 1e-9);
        assert_eq!(v.px_per_m, 6.0);
    }

    #[test]
    fn the_background_leaves_out_what_an_opaque_image_hides() {
        let area = |s: &Shape| match s {
            Shape::Mesh(m) => m
                .indices
                .chunks(3)
                .map(|t| {
                    let [a, b, c] = [t[0], t[1], t[2]].map(|i| m.vertices[i as usize].pos);
                    ((b - a).x * (c - a).y - (c - a).x * (b - a).y).abs() / 2.0
                })
                .sum::<f32>(),
            other => panic!("{other:?}"),
        };
        let map = Rect::from_min_max(Pos2::new(300.0, 100.0), Pos2::new(900.0, 700.0));
        assert_eq!(area(&background(map, None)), 360_000.0);
        // An image inside the map: the four bands around it, no more and no less.
        let image = Rect::from_min_max(Pos2::new(350.0, 150.0), Pos2::new(650.0, 550.0));
        assert_eq!(area(&background(map, Some(image))), 360_000.0 - 120_000.0);
        // Past an edge: only the part inside the map is left out; off the map, nothing is.
        let past = Rect::from_min_max(Pos2::new(800.0, 50.0), Pos2::new(1000.0, 300.0));
        assert_eq!(area(&background(map, Some(past))), 360_000.0 - 20_000.0);
        let off = Rect::from_min_max(Pos2::new(0.0, 0.0), Pos2::new(200.0, 90.0));
        assert_eq!(area(&background(map, Some(off))), 360_000.0);
    }

    #[test]
    fn oversized_images_shrink_to_the_texture_limit() {
        let img = ColorImage::filled([5000, 10], Color32::RED);
        let small = fit_to_side(img, 2048);
        assert_eq!(small.size, [1667, 4]);
    }
}
