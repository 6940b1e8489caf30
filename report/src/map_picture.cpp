// The pictures a run leaves for people: the map (the paper's Fig. 8, made printable: scale bar,
// north arrow, grid, legend, labels, an orthophoto underneath) and the errors' scatter (Fig. 6),
// drawn with Cairo (a real font through fontconfig; PNG and SVG from one drawing).
#include <sar/geo/error.hpp>
#include <sar/geo/geojson.hpp>
#include <sar/geo/json_node.hpp>
#include <sar/report/map_picture.hpp>

#include <cairo-svg.h>
#include <cairo.h>
#include <gdal_priv.h>
#include <ogr_spatialref.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <optional>

namespace sar::report {
namespace {

namespace fs = std::filesystem;

using Rgb = std::array<double, 3>;
// One colour per vehicle, in the order the legend names them (colour-blind safe, Okabe-Ito).
constexpr Rgb kVehicleColours[] = {{0.00, 0.45, 0.70}, {0.90, 0.62, 0.00}, {0.00, 0.62, 0.45}, {0.80, 0.47, 0.65},
                                   {0.34, 0.71, 0.91}, {0.84, 0.37, 0.00}, {0.45, 0.45, 0.45}, {0.94, 0.89, 0.26}};
constexpr const char* kFont = "DejaVu Sans";

struct Line {
  std::string vehicle, kind;
  std::vector<Eigen::Vector2d> ne_m;  // (north, east)
};

// Everything the map shows, in local metres.
struct Scene {
  geo::MultiPolygon area, excluded, covered;
  std::vector<Line> lines;
  bool planned = false;  // lines are planned routes (else the flown tracks)
  std::vector<std::string> vehicles;
  const MapMarks* marks = nullptr;
  std::string title;
  fs::path basemap;
};

// Local metres -> device units of a north-up map with margins for the labels and the legend.
struct View {
  double min_n = 1e300, min_e = 1e300, max_n = -1e300, max_e = -1e300, px_per_m = 1;
  double left = 80, top = 50, right = 260, bottom = 72;
  [[nodiscard]] double x(double e) const { return left + (e - min_e) * px_per_m; }
  [[nodiscard]] double y(double n) const { return top + (max_n - n) * px_per_m; }
  [[nodiscard]] double map_width() const { return (max_e - min_e) * px_per_m; }
  [[nodiscard]] double map_height() const { return (max_n - min_n) * px_per_m; }
  [[nodiscard]] int width() const { return static_cast<int>(std::ceil(left + map_width() + right)); }
  [[nodiscard]] int height() const { return static_cast<int>(std::ceil(top + map_height() + bottom)); }
  void grow(double n, double e) {
    min_n = std::min(min_n, n);
    max_n = std::max(max_n, n);
    min_e = std::min(min_e, e);
    max_e = std::max(max_e, e);
  }
};

nlohmann::json read_json(const fs::path& file) { return geo::parse_json(geo::read_text_file(file), file.string()); }

// A round length (1, 2 or 5 times a power of ten) near `about`.
double nice(double about) {
  const double p = std::pow(10.0, std::floor(std::log10(about)));
  for (double m : {1.0, 2.0, 5.0})
    if (m * p >= about * 0.7) return m * p;
  return 10 * p;
}

std::string metres(double m) {
  char b[32];
  if (std::abs(m) >= 1000 && std::fmod(std::abs(m), 1000) == 0)
    std::snprintf(b, sizeof b, "%.0f km", m / 1000);
  else
    std::snprintf(b, sizeof b, "%.0f m", m);
  return b;
}

void colour(cairo_t* cr, const Rgb& c, double alpha = 1.0) { cairo_set_source_rgba(cr, c[0], c[1], c[2], alpha); }

void text(cairo_t* cr, double x, double y, const std::string& s, double size, bool bold = false, double align = 0.0) {
  cairo_select_font_face(cr, kFont, CAIRO_FONT_SLANT_NORMAL, bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, size);
  cairo_text_extents_t e;
  cairo_text_extents(cr, s.c_str(), &e);
  cairo_move_to(cr, x - align * e.x_advance, y);
  cairo_show_text(cr, s.c_str());
}

void polygons_path(cairo_t* cr, const geo::MultiPolygon& mp, const View& v) {
  auto ring = [&](const auto& r) {
    for (std::size_t i = 0; i < r.size(); ++i) {
      if (i == 0)
        cairo_move_to(cr, v.x(r[i].x()), v.y(r[i].y()));
      else
        cairo_line_to(cr, v.x(r[i].x()), v.y(r[i].y()));
    }
    cairo_close_path(cr);
  };
  for (const auto& p : mp) {
    ring(p.outer());
    for (const auto& h : p.inners()) ring(h);
  }
}

// The 95 % ellipse: the unit circle scaled by the semi-axes and turned to the major azimuth
// (clockwise from north in a north-up picture).
void ellipse_path(cairo_t* cr, double x, double y, const db::ErrorEllipse& e, double px_per_m) {
  cairo_save(cr);
  cairo_translate(cr, x, y);
  cairo_rotate(cr, (e.major_azimuth_deg - 90.0) * M_PI / 180.0);
  cairo_scale(cr, std::max(e.semi_major_m * px_per_m, 0.5), std::max(e.semi_minor_m * px_per_m, 0.5));
  cairo_new_sub_path(cr);
  cairo_arc(cr, 0, 0, 1, 0, 2 * M_PI);
  cairo_restore(cr);
}

struct CloseDataset {
  void operator()(GDALDataset* d) const { GDALClose(d); }
};

struct Orthophoto {
  std::unique_ptr<GDALDataset, CloseDataset> dataset;
  std::array<double, 6> geotransform{};
};

Orthophoto open_orthophoto(const fs::path& file) {
  require_regular_file(file);
  GDALAllRegister();
  Orthophoto o;
  o.dataset.reset(GDALDataset::Open(file.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY));
  if (!o.dataset) throw InputError(file.string() + ": not a raster GDAL can read");
  if (o.dataset->GetGeoTransform(o.geotransform.data()) != CE_None || !o.dataset->GetSpatialRef())
    throw InputError(file.string() + ": no georeferencing (a geotransform and a CRS)");
  const int bands = o.dataset->GetRasterCount();
  if (bands != 1 && bands != 3 && bands != 4)
    throw InputError(file.string() + ": " + std::to_string(bands) + " bands; an orthophoto has 1 (grey), 3 (RGB) or 4 (RGBA)");
  double inverse[6];
  if (!GDALInvGeoTransform(o.geotransform.data(), inverse) || !std::isfinite(o.geotransform[1]) || !std::isfinite(o.geotransform[5]))
    throw InputError(file.string() + ": a geotransform that cannot be inverted (a pixel of zero size?)");
  OGRSpatialReference wgs84, image_srs(*o.dataset->GetSpatialRef());
  wgs84.SetWellKnownGeogCS("WGS84");
  std::unique_ptr<OGRCoordinateTransformation> to_image(OGRCreateCoordinateTransformation(&wgs84, &image_srs));
  if (!to_image) throw InputError(file.string() + ": its CRS cannot be reached from WGS84");
  return o;
}

// An orthophoto GeoTIFF (any projection GDAL knows) resampled onto the map's pixels.
std::optional<std::vector<std::uint32_t>> basemap_pixels(const fs::path& file, const View& v, const geo::LocalFrame& frame,
                                                         int w, int h) {
  Orthophoto photo = open_orthophoto(file);
  GDALDataset* ds = photo.dataset.get();
  double* gt = photo.geotransform.data();
  OGRSpatialReference wgs84, image_srs(*ds->GetSpatialRef());
  wgs84.SetWellKnownGeogCS("WGS84");
  for (auto* srs : {&wgs84, &image_srs}) srs->SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);  // x = lon, east
  std::unique_ptr<OGRCoordinateTransformation> to_image(OGRCreateCoordinateTransformation(&wgs84, &image_srs));
  if (!to_image) throw InputError(file.string() + ": its CRS cannot be reached from WGS84");
  double inv[6];
  if (!GDALInvGeoTransform(gt, inv)) throw InputError(file.string() + ": a geotransform that cannot be inverted");
  const int bands = ds->GetRasterCount();
  // Where each map pixel falls in the image.
  std::vector<double> px(static_cast<std::size_t>(w) * h), py(px.size());
  std::vector<int> ok(px.size());
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) {
      const std::size_t k = static_cast<std::size_t>(j) * w + i;
      const double e = v.min_e + (i + 0.5) / v.px_per_m, n = v.max_n - (j + 0.5) / v.px_per_m;
      const geo::Geodetic g = frame.to_geodetic({n, e, 0.0});
      px[k] = g.lon_deg;
      py[k] = g.lat_deg;
    }
  to_image->Transform(static_cast<int>(px.size()), px.data(), py.data(), nullptr, ok.data());
  double min_c = 1e300, max_c = -1e300, min_r = 1e300, max_r = -1e300;
  for (std::size_t k = 0; k < px.size(); ++k) {
    if (!ok[k]) continue;
    const double c = inv[0] + inv[1] * px[k] + inv[2] * py[k], r = inv[3] + inv[4] * px[k] + inv[5] * py[k];
    px[k] = c;
    py[k] = r;
    min_c = std::min(min_c, c), max_c = std::max(max_c, c), min_r = std::min(min_r, r), max_r = std::max(max_r, r);
  }
  const int x0 = std::max(0, static_cast<int>(std::floor(min_c))), y0 = std::max(0, static_cast<int>(std::floor(min_r)));
  const int x1 = std::min(ds->GetRasterXSize(), static_cast<int>(std::ceil(max_c)) + 1),
            y1 = std::min(ds->GetRasterYSize(), static_cast<int>(std::ceil(max_r)) + 1);
  if (x1 <= x0 || y1 <= y0) return std::nullopt;  // the image lies beside the map
  // The window read at about the map's resolution (GDAL averages down from its overviews).
  const int bw = std::min(x1 - x0, 2 * w), bh = std::min(y1 - y0, 2 * h);
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(bw) * bh * 3);
  for (int b = 0; b < 3; ++b) {
    GDALRasterBand* band = ds->GetRasterBand(std::min(b + 1, bands));
    if (band->RasterIO(GF_Read, x0, y0, x1 - x0, y1 - y0, rgb.data() + b, bw, bh, GDT_Byte, 3, 3 * bw) != CE_None)
      throw InputError(file.string() + ": the image cannot be read");
  }
  std::vector<std::uint32_t> out(static_cast<std::size_t>(w) * h, 0);  // ARGB, premultiplied; 0 = none
  for (std::size_t k = 0; k < out.size(); ++k) {
    if (!ok[k]) continue;
    const double c = (px[k] - x0) * bw / (x1 - x0), r = (py[k] - y0) * bh / (y1 - y0);
    if (c < 0 || r < 0 || c >= bw || r >= bh) continue;
    const std::size_t q = (static_cast<std::size_t>(r) * bw + static_cast<std::size_t>(c)) * 3;
    out[k] = 0xFF000000u | (std::uint32_t{rgb[q]} << 16) | (std::uint32_t{rgb[q + 1]} << 8) | rgb[q + 2];
  }
  return out;
}

// The orthophoto, or why it is not there: the map is drawn after landing and must not be lost.
std::string draw_basemap(cairo_t* cr, const Scene& s, const View& v, const geo::LocalFrame& frame) {
  if (s.basemap.empty()) return {};
  const int w = std::max(1, static_cast<int>(v.map_width())), h = std::max(1, static_cast<int>(v.map_height()));
  std::optional<std::vector<std::uint32_t>> pixels;
  try {
    pixels = basemap_pixels(s.basemap, v, frame, w, h);
  } catch (const InputError& e) {
    return std::string("basemap not drawn: ") + e.what();
  }
  if (!pixels) return "basemap not drawn: " + s.basemap.filename().string() + " does not reach the map";
  // Cairo's own image: an SVG surface keeps the source until it is written, longer than `pixels`.
  cairo_surface_t* img = cairo_image_surface_create(CAIRO_FORMAT_ARGB32, w, h);
  cairo_surface_flush(img);
  unsigned char* data = cairo_image_surface_get_data(img);
  const int stride = cairo_image_surface_get_stride(img);
  for (int j = 0; j < h; ++j)
    std::memcpy(data + static_cast<std::ptrdiff_t>(j) * stride, pixels->data() + static_cast<std::size_t>(j) * w, 4 * static_cast<std::size_t>(w));
  cairo_surface_mark_dirty(img);
  cairo_set_source_surface(cr, img, v.left, v.top);
  cairo_paint(cr);
  cairo_surface_destroy(img);
  return {};
}

double grid_step_m(const View& v) { return nice(std::max(v.max_n - v.min_n, v.max_e - v.min_e) / 6); }

void draw_grid_lines(cairo_t* cr, const View& v) {
  const double step = grid_step_m(v);
  cairo_new_path(cr);
  cairo_set_line_width(cr, 0.8);
  cairo_set_source_rgba(cr, 0.2, 0.2, 0.2, 0.55);
  const double dashes[] = {4, 3};
  cairo_set_dash(cr, dashes, 2, 0);
  for (double e = std::ceil(v.min_e / step) * step; e <= v.max_e; e += step) {
    cairo_move_to(cr, v.x(e), v.y(v.max_n));
    cairo_line_to(cr, v.x(e), v.y(v.min_n));
  }
  for (double n = std::ceil(v.min_n / step) * step; n <= v.max_n; n += step) {
    cairo_move_to(cr, v.x(v.min_e), v.y(n));
    cairo_line_to(cr, v.x(v.max_e), v.y(n));
  }
  cairo_stroke(cr);
  cairo_set_dash(cr, nullptr, 0, 0);
}

// The grid's labels, outside the map frame, and where it is measured from.
void draw_grid_labels(cairo_t* cr, const View& v, const geo::LocalFrame& frame) {
  const double step = grid_step_m(v);
  cairo_set_source_rgb(cr, 0.15, 0.15, 0.15);
  for (double e = std::ceil(v.min_e / step) * step; e <= v.max_e; e += step)
    text(cr, v.x(e), v.y(v.min_n) + 16, "E " + metres(std::abs(e) < 1e-9 ? 0 : e), 10, false, 0.5);
  for (double n = std::ceil(v.min_n / step) * step; n <= v.max_n; n += step)
    text(cr, v.left - 6, v.y(n) + 4, "N " + metres(std::abs(n) < 1e-9 ? 0 : n), 10, false, 1.0);
  char origin[200];
  const geo::Geodetic& o = frame.origin();
  std::snprintf(origin, sizeof origin, "grid every %s, metres north and east of the origin %.6f, %.6f (WGS84)",
                metres(step).c_str(), o.lat_deg, o.lon_deg);
  text(cr, v.left, v.y(v.min_n) + 38, origin, 10);
}

void draw_scale_and_north(cairo_t* cr, const View& v) {
  const double len_m = nice((v.max_e - v.min_e) / 5), len_px = len_m * v.px_per_m;
  const double x = v.left + 16, y = v.y(v.min_n) - 20;
  cairo_set_source_rgba(cr, 1, 1, 1, 0.8);
  cairo_rectangle(cr, x - 8, y - 24, len_px + 16, 34);
  cairo_fill(cr);
  for (int k = 0; k < 4; ++k) {  // alternating quarters
    cairo_rectangle(cr, x + k * len_px / 4, y - 4, len_px / 4, 6);
    if (k % 2)
      cairo_set_source_rgb(cr, 1, 1, 1);
    else
      cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_fill_preserve(cr);
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_set_line_width(cr, 0.8);
    cairo_stroke(cr);
  }
  text(cr, x, y - 9, "0", 10, false, 0.5);
  text(cr, x + len_px, y - 9, metres(len_m), 10, false, 0.5);
  // North arrow, top right of the map (the map is north up).
  const double ax = v.x(v.max_e) - 30, ay = v.top + 18;
  cairo_set_source_rgba(cr, 1, 1, 1, 0.8);
  cairo_new_path(cr);
  cairo_arc(cr, ax, ay + 18, 22, 0, 2 * M_PI);
  cairo_fill(cr);
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_move_to(cr, ax, ay);
  cairo_line_to(cr, ax + 9, ay + 30);
  cairo_line_to(cr, ax, ay + 24);
  cairo_close_path(cr);
  cairo_fill(cr);
  cairo_move_to(cr, ax, ay);
  cairo_line_to(cr, ax - 9, ay + 30);
  cairo_line_to(cr, ax, ay + 24);
  cairo_close_path(cr);
  cairo_set_line_width(cr, 1);
  cairo_stroke(cr);
  text(cr, ax, ay + 44, "N", 12, true, 0.5);
}

void draw_legend(cairo_t* cr, const Scene& s, const View& v) {
  const MapMarks& m = *s.marks;
  double x = v.left + v.map_width() + 20, y = v.top + 10;
  cairo_set_source_rgb(cr, 0, 0, 0);
  text(cr, x, y, "Legend", 13, true);
  y += 22;
  auto row = [&](const std::string& label, auto&& symbol) {
    cairo_new_path(cr);  // no line from the last label's end to the symbol
    cairo_save(cr);
    symbol(x + 12, y - 4);
    cairo_restore(cr);
    cairo_set_source_rgb(cr, 0, 0, 0);
    text(cr, x + 32, y, label, 11);
    y += 20;
  };
  for (std::size_t i = 0; i < s.vehicles.size(); ++i)
    row(s.vehicles[i] + (s.planned ? " route" : " track"), [&](double cx, double cy) {
      colour(cr, kVehicleColours[i % 8]);
      cairo_set_line_width(cr, 3);
      cairo_move_to(cr, cx - 12, cy);
      cairo_line_to(cr, cx + 12, cy);
      cairo_stroke(cr);
    });
  auto swatch = [&](const Rgb& c, double alpha, bool outline) {
    return [&, c, alpha, outline](double cx, double cy) {
      cairo_rectangle(cr, cx - 12, cy - 6, 24, 12);
      colour(cr, c, alpha);
      if (outline) {
        cairo_set_line_width(cr, 2);
        cairo_stroke(cr);
      } else {
        cairo_fill(cr);
      }
    };
  };
  row("search area", swatch({0.2, 0.2, 0.2}, 1.0, true));
  row("ground the cameras covered", swatch({0.55, 0.75, 0.95}, 0.45, false));
  row("excluded region", swatch({0.6, 0.4, 0.2}, 0.45, false));
  row("confirmed body: id, p_body", [&](double cx, double cy) {
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_set_line_width(cr, 2);
    cairo_move_to(cr, cx - 5, cy);
    cairo_line_to(cr, cx + 5, cy);
    cairo_move_to(cr, cx, cy - 5);
    cairo_line_to(cr, cx, cy + 5);
    cairo_stroke(cr);
  });
  row("its 95 % error ellipse", [&](double cx, double cy) {
    cairo_set_source_rgb(cr, 0.2, 0.2, 0.2);
    cairo_set_line_width(cr, 1);
    cairo_save(cr);
    cairo_translate(cr, cx, cy);
    cairo_scale(cr, 11, 6);
    cairo_arc(cr, 0, 0, 1, 0, 2 * M_PI);
    cairo_restore(cr);
    cairo_stroke(cr);
  });
  if (m.has_truth) {
    row("true body", [&](double cx, double cy) {
      cairo_set_source_rgb(cr, 0, 0.6, 0);
      cairo_set_line_width(cr, 2);
      cairo_arc(cr, cx, cy, 6, 0, 2 * M_PI);
      cairo_stroke(cr);
    });
    row("false positive", [&](double cx, double cy) {
      cairo_set_source_rgb(cr, 0.9, 0, 0);
      cairo_set_line_width(cr, 2);
      cairo_move_to(cr, cx - 6, cy - 6);
      cairo_line_to(cr, cx + 6, cy + 6);
      cairo_move_to(cr, cx - 6, cy + 6);
      cairo_line_to(cr, cx + 6, cy - 6);
      cairo_stroke(cr);
    });
    row("missed body", [&](double cx, double cy) {
      cairo_set_source_rgb(cr, 0.9, 0, 0);
      cairo_set_line_width(cr, 2);
      cairo_arc(cr, cx, cy, 9, 0, 2 * M_PI);
      cairo_stroke(cr);
    });
    if (!m.not_searched.empty())
      row("body not searched for (outside, excluded)", [&](double cx, double cy) {
        cairo_set_source_rgb(cr, 0.55, 0.55, 0.55);
        cairo_set_line_width(cr, 2);
        cairo_arc(cr, cx, cy, 6, 0, 2 * M_PI);
        cairo_stroke(cr);
      });
  }
  y += 10;
  cairo_set_source_rgb(cr, 0, 0, 0);
  text(cr, x, y, std::to_string(m.confirmed.size()) + " confirmed bodies", 11, true);
}

void draw_scene(cairo_t* cr, const Scene& s, const View& v, const geo::LocalFrame& frame) {
  const MapMarks& m = *s.marks;
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  cairo_rectangle(cr, v.left, v.top, v.map_width(), v.map_height());
  cairo_set_source_rgb(cr, 0.96, 0.96, 0.94);
  cairo_fill(cr);
  cairo_save(cr);
  cairo_rectangle(cr, v.left, v.top, v.map_width(), v.map_height());
  cairo_clip(cr);
  const std::string basemap_note = draw_basemap(cr, s, v, frame);
  cairo_set_fill_rule(cr, CAIRO_FILL_RULE_EVEN_ODD);
  polygons_path(cr, s.covered, v);
  cairo_set_source_rgba(cr, 0.55, 0.75, 0.95, 0.45);
  cairo_fill(cr);
  polygons_path(cr, s.excluded, v);
  cairo_set_source_rgba(cr, 0.6, 0.4, 0.2, 0.45);
  cairo_fill(cr);
  polygons_path(cr, s.area, v);
  cairo_set_source_rgb(cr, 0.2, 0.2, 0.2);
  cairo_set_line_width(cr, 2);
  cairo_stroke(cr);
  draw_grid_lines(cr, v);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  for (const auto& l : s.lines) {
    const auto at = std::find(s.vehicles.begin(), s.vehicles.end(), l.vehicle) - s.vehicles.begin();
    colour(cr, kVehicleColours[static_cast<std::size_t>(at) % 8], 0.9);
    const bool sweep = l.kind == "sweep" || l.kind == "connect" || l.kind == "track";
    cairo_set_line_width(cr, sweep ? 1.6 : 1.0);
    for (std::size_t i = 0; i < l.ne_m.size(); ++i) {
      if (i == 0)
        cairo_move_to(cr, v.x(l.ne_m[i].y()), v.y(l.ne_m[i].x()));
      else
        cairo_line_to(cr, v.x(l.ne_m[i].y()), v.y(l.ne_m[i].x()));
    }
    cairo_stroke(cr);
  }
  // Bodies as rings: true (green), not searched for (grey), missed (a wider red ring).
  auto ring = [&](const MapPoint& t, double r, double g, double b, double radius_px) {
    cairo_set_source_rgb(cr, r, g, b);
    cairo_set_line_width(cr, 2);
    cairo_new_sub_path(cr);
    cairo_arc(cr, v.x(t.east_m), v.y(t.north_m), radius_px, 0, 2 * M_PI);
    cairo_stroke(cr);
  };
  for (const auto& t : m.truth) ring(t, 0, 0.6, 0, 6);
  for (const auto& t : m.not_searched) ring(t, 0.55, 0.55, 0.55, 6);
  for (const int i : m.missed_truth) ring(m.truth.at(static_cast<std::size_t>(i)), 0.9, 0, 0, 12);
  for (std::size_t k = 0; k < m.confirmed.size(); ++k) {
    const auto& l = m.confirmed[k];
    const double x = v.x(l.east_m), y = v.y(l.north_m);
    const bool false_positive =
        m.has_truth && (k >= m.confirmed_truth.size() || m.confirmed_truth[k] == MapMarks::kFalsePositive);
    ellipse_path(cr, x, y, l.error_ellipse_95(), v.px_per_m);
    cairo_set_source_rgba(cr, 0.15, 0.15, 0.15, 0.9);
    cairo_set_line_width(cr, 1);
    cairo_stroke(cr);
    if (false_positive)
      cairo_set_source_rgb(cr, 0.9, 0, 0);
    else
      cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_set_line_width(cr, 2);
    const double r = false_positive ? 6 : 5;
    if (false_positive) {
      cairo_move_to(cr, x - r, y - r), cairo_line_to(cr, x + r, y + r), cairo_move_to(cr, x - r, y + r), cairo_line_to(cr, x + r, y - r);
    } else {
      cairo_move_to(cr, x - r, y), cairo_line_to(cr, x + r, y), cairo_move_to(cr, x, y - r), cairo_line_to(cr, x, y + r);
    }
    cairo_stroke(cr);
    char label[64];
    std::snprintf(label, sizeof label, "%lld  %.2f", static_cast<long long>(l.id), l.p_body());
    // A halo keeps the label legible over the orthophoto and the routes.
    cairo_select_font_face(cr, kFont, CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
    cairo_set_font_size(cr, 11);
    cairo_move_to(cr, x + 8, y - 7);
    cairo_text_path(cr, label);
    cairo_set_source_rgba(cr, 1, 1, 1, 0.85);
    cairo_set_line_width(cr, 3);
    cairo_stroke(cr);
    cairo_set_source_rgb(cr, 0, 0, 0);
    text(cr, x + 8, y - 7, label, 11, true);
  }
  cairo_restore(cr);
  cairo_rectangle(cr, v.left, v.top, v.map_width(), v.map_height());
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_set_line_width(cr, 1);
  cairo_stroke(cr);
  draw_grid_labels(cr, v, frame);
  draw_scale_and_north(cr, v);
  draw_legend(cr, s, v);
  cairo_set_source_rgb(cr, 0, 0, 0);
  text(cr, v.left, 30, s.title, 16, true);
  if (!basemap_note.empty()) {
    cairo_set_source_rgb(cr, 0.8, 0, 0);
    text(cr, v.left, v.y(v.min_n) + 54, basemap_note.substr(0, 160), 10);
  }
}

void check(cairo_status_t status, const fs::path& file) {
  if (status != CAIRO_STATUS_SUCCESS) throw InputError(file.string() + ": cannot write (" + cairo_status_to_string(status) + ")");
}

// The same drawing as PNG and as SVG.
template <typename Draw>
void write_png_and_svg(const fs::path& png, const fs::path& svg, int w, int h, Draw&& draw) {
  cairo_surface_t* raster = cairo_image_surface_create(CAIRO_FORMAT_RGB24, w, h);
  cairo_t* cr = cairo_create(raster);
  draw(cr);
  cairo_destroy(cr);
  const cairo_status_t png_status = cairo_surface_write_to_png(raster, png.c_str());
  cairo_surface_destroy(raster);
  check(png_status, png);
  if (svg.empty()) return;
  cairo_surface_t* vector = cairo_svg_surface_create(svg.c_str(), w, h);
  cr = cairo_create(vector);
  draw(cr);
  cairo_destroy(cr);
  cairo_surface_finish(vector);
  const cairo_status_t svg_status = cairo_surface_status(vector);
  cairo_surface_destroy(vector);
  check(svg_status, svg);
}

Scene read_scene(const fs::path& outdir, const geo::LocalFrame& frame, const MapMarks& marks) {
  Scene s;
  s.marks = &marks;
  s.title = "sar: confirmed bodies";
  if (fs::exists(outdir / "map.json")) {  // what the run said about its map: a title, an orthophoto
    const nlohmann::json j = read_json(outdir / "map.json");
    const geo::Node n(j, (outdir / "map.json").string());
    s.title = n.string("title", s.title);
    s.basemap = n.string("basemap", "");
  }
  for (const auto& [file, into] : {std::pair{"search-area.geojson", &s.area}, std::pair{"excluded.geojson", &s.excluded}})
    if (fs::exists(outdir / file))
      for (auto& f : geo::read_polygon_features(outdir / file, frame)) into->insert(into->end(), f.shape.begin(), f.shape.end());
  auto read_lines = [&](const fs::path& file) {
    // Held in a local: a range-for over a member of a temporary reads freed memory (ASan found it).
    const nlohmann::json doc = fs::exists(file) ? read_json(file) : nlohmann::json::object();
    if (!doc.contains("features")) return;
    for (const auto& f : doc["features"]) {
      if (f["geometry"]["type"] != "LineString") continue;
      Line line{f["properties"].value("vehicle", "?"), f["properties"].value("kind", ""), {}};
      for (const auto& c : f["geometry"]["coordinates"]) {
        const Eigen::Vector3d ned = frame.to_ned({c[1].get<double>(), c[0].get<double>(), frame.origin().alt_m});
        line.ne_m.emplace_back(ned.x(), ned.y());
      }
      if (std::find(s.vehicles.begin(), s.vehicles.end(), line.vehicle) == s.vehicles.end()) s.vehicles.push_back(line.vehicle);
      s.lines.push_back(std::move(line));
    }
  };
  read_lines(outdir / "scan-routes.geojson");
  s.planned = !s.lines.empty();
  if (!s.planned) read_lines(outdir / "track.geojson");  // a replayed flight: the track it flew
  if (fs::exists(outdir / "track.geojson")) {
    const nlohmann::json doc = read_json(outdir / "track.geojson");
    for (const auto& f : doc.value("features", nlohmann::json::array())) {
      if (f["properties"].value("kind", "") != "covered") continue;
      for (auto& c : geo::parse_polygon_features(f.dump(), (outdir / "track.geojson").string(), frame))
        s.covered.insert(s.covered.end(), c.shape.begin(), c.shape.end());
    }
  }
  return s;
}

}  // namespace

void draw_map(const fs::path& outdir, const db::Database& map, const MapMarks& marks) {
  const geo::LocalFrame& frame = map.frame();
  const Scene s = read_scene(outdir, frame, marks);
  View v;
  for (const auto& mp : {&s.area, &s.covered})
    for (const auto& poly : *mp)
      for (const auto& q : poly.outer()) v.grow(q.y(), q.x());
  for (const auto& l : s.lines)
    for (const auto& q : l.ne_m) v.grow(q.x(), q.y());
  for (const auto& t : marks.truth) v.grow(t.north_m, t.east_m);
  for (const auto& t : marks.not_searched) v.grow(t.north_m, t.east_m);
  for (const auto& l : marks.confirmed) v.grow(l.north_m, l.east_m);
  if (v.min_n > v.max_n) return;
  const double pad_m = std::max(15.0, 0.05 * std::max(v.max_n - v.min_n, v.max_e - v.min_e));
  v.grow(v.min_n - pad_m, v.min_e - pad_m);
  v.grow(v.max_n + pad_m, v.max_e + pad_m);
  // About 1400 px across whatever the extent (a picture of a wide area is coarser, never huge).
  v.px_per_m = std::min(6.0, 1400.0 / std::max({v.max_n - v.min_n, v.max_e - v.min_e, 1.0}));
  write_png_and_svg(outdir / "map.png", outdir / "map.svg", v.width(), v.height(),
                    [&](cairo_t* cr) { draw_scene(cr, s, v, frame); });
}

void draw_errors(const fs::path& outdir, const std::vector<std::pair<double, double>>& errors_ne_m) {
  const int size = 640, margin = 60;
  const double half_m = 6.0, px_per_m = (size - 2 * margin) / (2 * half_m);
  const double cx = size / 2.0, cy = size / 2.0;
  write_png_and_svg(outdir / "errors.png", {}, size, size, [&](cairo_t* cr) {
    cairo_set_source_rgb(cr, 1, 1, 1);
    cairo_paint(cr);
    // Rings at 1..5 m, labelled.
    cairo_set_line_width(cr, 1);
    for (int r = 1; r <= 5; ++r) {
      cairo_set_source_rgb(cr, 0.8, 0.8, 0.8);
      cairo_new_sub_path(cr);
      cairo_arc(cr, cx, cy, r * px_per_m, 0, 2 * M_PI);
      cairo_stroke(cr);
      cairo_set_source_rgb(cr, 0.45, 0.45, 0.45);
      text(cr, cx + r * px_per_m * std::cos(M_PI / 4) + 3, cy - r * px_per_m * std::sin(M_PI / 4) - 3, std::to_string(r) + " m", 10);
    }
    // Axes in metres with ticks.
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_move_to(cr, margin, cy), cairo_line_to(cr, size - margin, cy);
    cairo_move_to(cr, cx, margin), cairo_line_to(cr, cx, size - margin);
    for (int t = -6; t <= 6; t += 2) {
      cairo_move_to(cr, cx + t * px_per_m, cy - 4), cairo_line_to(cr, cx + t * px_per_m, cy + 4);
      cairo_move_to(cr, cx - 4, cy - t * px_per_m), cairo_line_to(cr, cx + 4, cy - t * px_per_m);
    }
    cairo_stroke(cr);
    for (int t = -6; t <= 6; t += 2) {
      if (t == 0) continue;
      text(cr, cx + t * px_per_m, cy + 18, std::to_string(t), 10, false, 0.5);
      text(cr, cx - 8, cy - t * px_per_m + 4, std::to_string(t), 10, false, 1.0);
    }
    text(cr, size - margin, cy - 10, "east error (m)", 12, false, 1.0);
    text(cr, cx + 8, margin - 8, "north error (m)", 12);
    for (const auto& [n, e] : errors_ne_m) {
      cairo_set_source_rgba(cr, 0.8, 0.25, 0.1, 0.85);
      cairo_new_sub_path(cr);
      cairo_arc(cr, cx + e * px_per_m, cy - n * px_per_m, 4.5, 0, 2 * M_PI);
      cairo_fill(cr);
    }
    std::string summary = std::to_string(errors_ne_m.size()) + " bodies";
    if (errors_ne_m.size() >= 2) {  // the mean (the bias) and the 95 % ellipse of the errors
      Eigen::Vector2d mean = Eigen::Vector2d::Zero();
      for (const auto& [n, e] : errors_ne_m) mean += Eigen::Vector2d(n, e);
      mean /= static_cast<double>(errors_ne_m.size());
      Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
      for (const auto& [n, e] : errors_ne_m) {
        const Eigen::Vector2d d = Eigen::Vector2d(n, e) - mean;
        cov += d * d.transpose();
      }
      cov /= static_cast<double>(errors_ne_m.size() - 1);
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
      const double chi2_95 = 5.991;  // two degrees of freedom
      const Eigen::Vector2d major = eig.eigenvectors().col(1);
      db::ErrorEllipse el{std::sqrt(std::max(0.0, chi2_95 * eig.eigenvalues()(1))),
                          std::sqrt(std::max(0.0, chi2_95 * eig.eigenvalues()(0))),
                          std::atan2(major.y(), major.x()) * 180.0 / M_PI};
      ellipse_path(cr, cx + mean.y() * px_per_m, cy - mean.x() * px_per_m, el, px_per_m);
      cairo_set_source_rgb(cr, 0.1, 0.3, 0.8);
      cairo_set_line_width(cr, 2);
      cairo_stroke(cr);
      const double mx = cx + mean.y() * px_per_m, my = cy - mean.x() * px_per_m;
      cairo_move_to(cr, mx - 7, my), cairo_line_to(cr, mx + 7, my), cairo_move_to(cr, mx, my - 7), cairo_line_to(cr, mx, my + 7);
      cairo_stroke(cr);
      char b[160];
      std::snprintf(b, sizeof b, "; mean (blue +) %.2f m N, %.2f m E; 95 %% ellipse %.2f x %.2f m", mean.x(), mean.y(),
                    el.semi_major_m, el.semi_minor_m);
      summary += b;
    }
    cairo_set_source_rgb(cr, 0, 0, 0);
    text(cr, 20, 28, "Geolocation errors (estimate - truth)", 15, true);
    text(cr, 20, size - 20, summary, 11);
  });
}

void check_basemap(const fs::path& file) { (void)open_orthophoto(file); }

MapMarks confirmed_only(const db::Database& map) {
  MapMarks m;
  m.confirmed = map.locations(db::LocationStatus::confirmed);
  m.confirmed_truth.assign(m.confirmed.size(), -1);
  return m;
}

}  // namespace sar::report
