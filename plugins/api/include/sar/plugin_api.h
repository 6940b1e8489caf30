/* The plugin boundary of the sar mission executive: the one header the executive and its plugins
 * share. Plain C: structs, enums and function pointers only; no exceptions cross it.
 *
 * Rules (docs/plugins.md):
 * - A plugin exports one symbol, sar_plugin_entry, returning its descriptor. The descriptor and
 *   every function table start with their own size, so a newer host can tell an older plugin's
 *   shorter table; fields and function pointers are only ever appended. A host accepts a plugin
 *   of any ABI from SAR_PLUGIN_ABI_OLDEST to its own: what an older plugin's table lacks, it does
 *   without (every function appended since ABI 1 is optional).
 * - A struct that crosses in both directions (sar_frame) carries its size after its ABI-1 fields:
 *   the host fills the whole struct with defaults and sets struct_size to its own sizeof before it
 *   hands it to a plugin; a plugin writes no more than struct_size bytes and sets struct_size to
 *   what it wrote. An ABI-1 plugin writes only the ABI-1 fields, and the defaults stand.
 * - Every call returns a sar_status; on anything but SAR_OK the plugin writes a NUL-terminated
 *   reason into the caller's message buffer (truncated to its size).
 * - Image views, strings and arrays a plugin hands out stay valid until the next call on the same
 *   instance (for a platform: the next call for the same vehicle).
 * - Threads: a detector instance is called from one thread at a time. A platform instance's
 *   next_frame may be called concurrently for different vehicles, never twice at once for one
 *   vehicle; its other functions are called from one thread while no next_frame runs. Distinct
 *   instances may run concurrently. The host keeps this with a lock per platform instance
 *   (tests/executive/plugins/contract_platform.cpp checks it). A platform whose clock stops
 *   (10 000 calls in a row without t_s moving) loses that vehicle; the others fly on.
 * - Units are in the names: local NED metres around the mission origin, radians, seconds. */
#ifndef SAR_PLUGIN_API_H
#define SAR_PLUGIN_API_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define SAR_PLUGIN_ABI_VERSION                                                                       \
  3u                               /* 2: sar_frame's size and gimbal, platform info, optional hooks; \
                                      3: truth_bodies' SAR_END (no truth) apart from a truth of no body */
#define SAR_PLUGIN_ABI_OLDEST 1u   /* the oldest ABI a host of this header loads */
#define SAR_PLUGIN_ENTRY_SYMBOL "sar_plugin_entry"

typedef enum sar_status {
  SAR_OK = 0,
  SAR_ERROR = 1,         /* this call failed; the instance is still usable */
  SAR_BAD_INPUT = 2,     /* the configuration or the data handed in is wrong */
  SAR_END = 3,           /* no more frames: the platform's vehicle has landed */
  SAR_NO_FRAME = 4       /* platform: this tick has no usable frame (dropped, sensor fault) */
} sar_status;

typedef enum sar_plugin_kind { SAR_PLUGIN_DETECTOR = 1, SAR_PLUGIN_PLATFORM = 2 } sar_plugin_kind;

typedef enum sar_pixel_format {
  SAR_PIXEL_GRAY8 = 1,   /* 8-bit thermal with automatic gain, or grey colour */
  SAR_PIXEL_GRAY16 = 2,  /* 16-bit radiometric thermal counts */
  SAR_PIXEL_BGR8 = 3     /* 8-bit colour, blue green red */
} sar_pixel_format;

/* A view of pixels owned by whoever handed it out. */
typedef struct sar_image_view {
  const uint8_t* data;
  int32_t width_px, height_px;
  int32_t stride_bytes;
  int32_t format; /* sar_pixel_format */
} sar_image_view;

/* The vehicle's MEASURED state that goes with a frame pair. */
typedef struct sar_vehicle_state {
  double t_s;                            /* image capture time on the mission clock */
  double north_m, east_m, down_m;        /* GPS position, local NED */
  double roll_rad, pitch_rad, yaw_rad;   /* attitude, aerospace ZYX */
  double pan_rad, tilt_rad;              /* PTU reading */
  int32_t route_index;                   /* waypoint being flown to; -1 taking off */
  int32_t airborne;                      /* 0 on the ground */
} sar_vehicle_state;

typedef struct sar_frame {
  int64_t frame_index;
  sar_vehicle_state state;
  sar_image_view thermal;
  sar_image_view colour;  /* data NULL: no colour frame (a thermal-only camera, or this frame) */
  /* ABI 2 */
  uint32_t struct_size;   /* see the rules above; 0 never written by a host */
  int32_t gimbal_world;   /* 1: the camera is pointed by gimbal_*_rad in the world frame (aerospace
                           * ZYX of the camera, yaw a heading); state.pan_rad/tilt_rad are unused */
  double gimbal_roll_rad, gimbal_pitch_rad, gimbal_yaw_rad;
} sar_frame;

typedef enum sar_event_kind {
  SAR_EVENT_BODY_CONFIRMED = 1,  /* a location passed the saliency rule (its p_body, or one look's) */
  SAR_EVENT_FAULT = 2,           /* something went wrong and was handled; text says what */
  SAR_EVENT_INFO = 3
} sar_event_kind;

typedef struct sar_event {
  int32_t kind; /* sar_event_kind */
  double t_s;
  int64_t location_id;
  double north_m, east_m, lat_deg, lon_deg;
  double p_body, t_frame_s;
  char text[256];
} sar_event;

/* The host's sink for events; called from the thread that called the plugin. */
typedef void (*sar_event_sink)(void* host_context, const sar_event* event);

/* What one frame did (detector). */
typedef struct sar_frame_result {
  int32_t candidates;          /* geolocated thermal candidates */
  int32_t classified_body;     /* of which the colour classifier said body */
  int32_t dropped_excluded;    /* inside excluded regions */
  int32_t locations_created, locations_merged, locations_in_view;
  int32_t newly_confirmed;
  double thermal_ms, classification_ms, map_ms, total_ms;
} sar_frame_result;

typedef struct sar_detector_api {
  uint32_t struct_size;
  /* config_json: docs/plugins.md, "body_detector". */
  sar_status (*create)(const char* config_json, sar_event_sink sink, void* host_context, void** instance,
                       char* message, size_t message_size);
  void (*destroy)(void* instance);
  sar_status (*process_frame)(void* instance, const sar_frame* frame, sar_frame_result* result, char* message,
                              size_t message_size);
  /* Flushes the onboard database (checkpoint); called once after the last frame. */
  sar_status (*finish)(void* instance, char* message, size_t message_size);
} sar_detector_api;

/* What a platform is (ABI 2). */
typedef struct sar_platform_info {
  uint32_t struct_size;
  int32_t flies_routes;  /* 1: vehicles fly the routes handed to add_vehicle (a simulator, a real
                          * vehicle); 0: recorded tracks are replayed and routes are ignored */
} sar_platform_info;

/* What a platform knows of one vehicle (ABI 2). */
typedef struct sar_vehicle_info {
  uint32_t struct_size;
  int64_t frames_expected;  /* frame pairs it will deliver; -1 unknown */
} sar_vehicle_info;

/* A true body, for evaluation only (simulated platforms). */
typedef struct sar_truth_body {
  char id[64];
  double north_m, east_m, lat_deg, lon_deg;
  int32_t dummy; /* 1: a dummy, 0: a person */
} sar_truth_body;

/* A route point handed to the platform: local NED, speed on the way there. */
typedef struct sar_waypoint {
  double north_m, east_m, down_m;
  double speed_mps;
  double hold_s;
} sar_waypoint;

/* One vehicle as the platform flies it. */
typedef struct sar_platform_vehicle {
  const char* id;
  double home_north_m, home_east_m, home_down_m;
  const sar_waypoint* route;
  size_t route_size;
  const char* thermal_camera_yaml; /* absolute paths */
  const char* colour_camera_yaml;
  double colour_offset_m[3];       /* colour camera in the PTU head frame (forward, right, down) */
  double max_speed_mps, max_accel_mps2, max_yaw_rate_dps, climb_rate_mps;
  double frame_rate_hz;
  /* The cameras record while the vehicle flies to waypoints record_after_index + 1 ..
   * record_until_index (the scan, S to E); elsewhere frames carry the state only. */
  int32_t record_after_index, record_until_index;
} sar_platform_vehicle;

typedef struct sar_platform_api {
  uint32_t struct_size;
  /* config_json: docs/plugins.md, "sim_platform". */
  sar_status (*create)(const char* config_json, sar_event_sink sink, void* host_context, void** instance,
                       char* message, size_t message_size);
  void (*destroy)(void* instance);
  /* Adds a vehicle; returns its index in *vehicle. */
  sar_status (*add_vehicle)(void* instance, const sar_platform_vehicle* vehicle, int32_t* index, char* message,
                            size_t message_size);
  /* The next frame pair of one vehicle: SAR_OK, SAR_NO_FRAME (tick skipped; *frame has the time),
   * SAR_END (landed). Different vehicles may be asked from different threads. */
  sar_status (*next_frame)(void* instance, int32_t vehicle, sar_frame* frame, char* message, size_t message_size);
  /* Ground truth, when the platform knows it (simulation): writes up to capacity bodies and sets
   * *count to all it holds (0: the truth is that no body lies there). SAR_END: this run has no
   * truth (a recording without one). NULL in a platform without truth (a real vehicle). */
  sar_status (*truth_bodies)(void* instance, sar_truth_body* bodies, size_t capacity, size_t* count, char* message,
                             size_t message_size);
  /* The vehicle's true position at its last frame (evaluation; NaN when unknown). May be NULL. */
  sar_status (*true_position)(void* instance, int32_t vehicle, double* north_m, double* east_m, double* down_m,
                              char* message, size_t message_size);
  /* ABI 2, optional (NULL or absent: flies_routes 1). */
  sar_status (*info)(void* instance, sar_platform_info* info, char* message, size_t message_size);
  /* ABI 2, optional (NULL or absent: frames_expected -1). */
  sar_status (*vehicle_info)(void* instance, int32_t vehicle, sar_vehicle_info* info, char* message,
                             size_t message_size);
} sar_platform_api;

typedef struct sar_plugin_descriptor {
  uint32_t abi_version; /* SAR_PLUGIN_ABI_VERSION the plugin was built against */
  uint32_t struct_size; /* sizeof(sar_plugin_descriptor) of the plugin */
  const char* name;
  int32_t kind;         /* sar_plugin_kind */
  const sar_detector_api* detector; /* for SAR_PLUGIN_DETECTOR */
  const sar_platform_api* platform; /* for SAR_PLUGIN_PLATFORM */
} sar_plugin_descriptor;

typedef const sar_plugin_descriptor* (*sar_plugin_entry_fn)(uint32_t host_abi_version);

#ifdef __cplusplus
}
#endif

#endif /* SAR_PLUGIN_API_H */
