# Small helpers shared by the HUD, the start menu and the controls card: one look for all text.
extends RefCounted

const RED := Color(0.95, 0.3, 0.28)
const BLUE := Color(0.35, 0.6, 1.0)
const TEXT := Color(0.94, 0.94, 0.96)
const DIM := Color(0.7, 0.72, 0.78)


static func label(text: String, size: int, color: Color = TEXT) -> Label:
	var l := Label.new()
	l.text = text
	l.add_theme_font_size_override("font_size", size)
	l.add_theme_color_override("font_color", color)
	l.add_theme_color_override("font_outline_color", Color(0, 0, 0, 0.85))
	l.add_theme_constant_override("outline_size", maxi(2, size / 6))
	return l


## A dark, rounded, slightly transparent panel.
static func panel(alpha: float = 0.72) -> PanelContainer:
	var p := PanelContainer.new()
	var style := StyleBoxFlat.new()
	style.bg_color = Color(0.05, 0.06, 0.09, alpha)
	style.set_corner_radius_all(8)
	style.set_content_margin_all(12)
	style.border_color = Color(1, 1, 1, 0.12)
	style.set_border_width_all(1)
	p.add_theme_stylebox_override("panel", style)
	return p


static func clock_text(seconds: float) -> String:
	var s := int(ceil(maxf(seconds - 0.001, 0.0)))  # 55.0000x s reads 0:55
	return "%d:%02d" % [floori(s / 60.0), s % 60]
