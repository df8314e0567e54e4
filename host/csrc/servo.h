/// Host servo: everything with a deadline on the host side of the gripper (DESIGN.md "Real-time host
/// runtime"). One state struct holds the device decoders (core_c's frame codec for the gripper and the two
/// velocity-sensor links, RDT records of the two ATI Net F/T boxes), the supervisor, core_c's grasp-force
/// PI and setpoint path, and lossless rings of every tick, every velocity window and every other frame for
/// the Python side to drain.
///
/// Two ways to drive the same state, so lockstep and real time run identical host C:
///  - lockstep: the caller feeds bytes with their arrival time (sg_servo_feed_serial / sg_servo_feed_ft),
///    calls sg_servo_tick once per period and moves sg_servo_take_tx bytes to the device (servo_lockstep.h);
///  - real time: sg_servo_start hands the device file descriptors to one POSIX thread that reads them as
///    data arrives, ticks at absolute deadlines (clock_nanosleep TIMER_ABSTIME on CLOCK_MONOTONIC,
///    SCHED_FIFO and mlockall where permitted) and writes the commands. It owns the fds from then on.
///
/// Every call below is thread-safe against the running thread (a short mutex around state only, never
/// around I/O). Time stamps are CLOCK_MONOTONIC µs (time.monotonic() × 1e6 in Python) or, in lockstep, the
/// plant's clock. Host-only: never built into firmware.
#ifndef SG_SERVO_H
#define SG_SERVO_H

#include <stddef.h>
#include <stdint.h>
#include "sg/force_pi.h"
#include "sg/proto.h"
#include "sg/setpoint.h"
#include "slip.h"

#ifdef __cplusplus
extern "C" {
#endif

/// Sizes. Rings are lossless until full; what a full ring cannot take is counted (sg_servo_snapshot_t).
enum sg_servo_size {
    SG_SERVO_LINKS = 3,          ///< serial links: gripper, velocity sensor of finger 1, of finger 2
    SG_SERVO_BOXES = 2,          ///< Net F/T boxes: finger 1, finger 2
    SG_SERVO_TICK_RING = 16384,  ///< ticks kept for the drain (32 s at 500 Hz)
    SG_SERVO_WINDOW_RING = 256,  ///< velocity windows per finger (2 s at 120 Hz)
    SG_SERVO_FRAME_RING = 1024,  ///< other frames (telemetry, replies) of all links
    SG_SERVO_TX_BYTES = 4096,    ///< bytes queued towards one link
    SG_SERVO_SEQ_WINDOW = 1024,  ///< RDT sequence numbers remembered for loss / reorder accounting
    SG_SERVO_SEQ_BYTES = 128     ///< bytes of the bitmap of those (SG_SERVO_SEQ_WINDOW / 8)
};

/// Links (index of sg_servo_feed_serial, sg_servo_take_tx, sg_servo_set_fd).
enum sg_servo_link { SG_SERVO_GRIPPER = 0, SG_SERVO_VELSENSE1 = 1, SG_SERVO_VELSENSE2 = 2 };

/// What the servo commands each period.
enum sg_servo_mode {
    SG_SERVO_IDLE = 0,   ///< nothing: the gripper's firmware decides (idle, or its watchdog policy)
    SG_SERVO_FORCE = 1,  ///< grasp-force control on f_d (closed loop, open loop when the supervisor says so)
    SG_SERVO_OPEN = 2    ///< feed-forward only, V = −f_d/k_f through the setpoint path, no PI: a known voltage
                         ///< (opening the fingers to release: f_d = −V_open·k_f), whatever the F/T sensors say
};

/// Named flags of one supervisor step (sg_supervisor_output_t.flags, sg_servo_tick_t.flags).
enum sg_supervisor_flag {
    SG_SUP_FT1_STALE = 1,       ///< box 1's newest record is older than ft_max_age_us (or none ever came)
    SG_SUP_FT2_STALE = 2,
    SG_SUP_FT1_NEVER = 4,       ///< box 1 never answered
    SG_SUP_FT2_NEVER = 8,
    SG_SUP_FT1_STATUS = 16,     ///< box 1's newest record reports a device error in its status word
    SG_SUP_FT2_STATUS = 32,
    SG_SUP_FT1_SATURATED = 64,  ///< box 1 reports transducer saturation or an A/D error (status bit 17)
    SG_SUP_FT2_SATURATED = 128,
    SG_SUP_LINK_DOWN = 256,     ///< the gripper link failed: no command is sent until a new fd is handed over
    SG_SUP_FD_CLAMPED = 512,    ///< the requested f_d was beyond ±max_force and was clamped
    SG_SUP_FD_NONFINITE = 1024, ///< the requested f_d was NaN or infinite; the last finite one is used
    SG_SUP_OPEN_LOOP = 2048,    ///< no trustworthy force measurement: feed-forward voltage V = −f_d/k_f
    SG_SUP_NO_COMMAND = 4096,   ///< nothing is sent this period (idle, or the link is down)
    SG_SUP_VEL1_STALE = 8192,   ///< finger 1's velocity board sent no window for velocity_max_age_us (or never)
    SG_SUP_VEL2_STALE = 16384   ///< (for the slip controllers above the servo; the force loop does not use it)
};

/// Supervisor limits.
typedef struct sg_supervisor_config {
    uint32_t ft_max_age_us;  ///< a record older than this is stale, µs, > 0 (50000: the paper's 500 Hz loop)
    float max_force;         ///< |f_d| limit, N, > 0 (45: the gripper's measured maximum)
    uint32_t velocity_max_age_us; ///< a velocity window older than this is stale, µs, > 0 (100000: 12 windows)
} sg_supervisor_config_t;

/// One supervisor step's time-stamped inputs.
typedef struct sg_supervisor_input {
    uint64_t now_us;                        ///< time of the step, µs
    uint64_t ft_arrival_us[SG_SERVO_BOXES]; ///< arrival of each box's newest usable record, µs
    uint8_t ft_seen[SG_SERVO_BOXES];        ///< 1 once the box sent a record
    uint32_t ft_status[SG_SERVO_BOXES];     ///< status word of each box's newest record
    uint64_t window_arrival_us[SG_SERVO_BOXES]; ///< arrival of each finger's newest velocity window, µs
    uint8_t window_seen[SG_SERVO_BOXES];    ///< 1 once the finger's board sent a window
    uint8_t link_up;                        ///< 1 while the gripper link works
    uint8_t mode;                           ///< sg_servo_mode
    float f_d;                              ///< requested grasp force, N (any value, NaN included)
    float f_d_last;                         ///< last finite, clamped f_d, N
} sg_supervisor_input_t;

/// What the step decided.
typedef struct sg_supervisor_output {
    uint32_t flags;  ///< sg_supervisor_flag bits
    float f_d;       ///< grasp force to control to, N: finite, |f_d| ≤ max_force
} sg_supervisor_output_t;

/// Defaults: 50 ms (the paper's 500 Hz loop), 45 N, 100 ms.
void sg_supervisor_default_config(sg_supervisor_config_t *cfg);

/// Pure decision on time-stamped inputs, no state: stale or never-seen boxes and records whose status
/// reports an error or saturation give OPEN_LOOP; a failed link or idle mode gives NO_COMMAND; f_d is
/// clamped to ±max_force and a non-finite request is replaced by f_d_last. A status word that is only the
/// latched monitor condition (0x80010000: a user threshold, not a device fault) does not count as an error.
void sg_supervisor_step(const sg_supervisor_config_t *cfg, const sg_supervisor_input_t *in,
                        sg_supervisor_output_t *out);

/// Why the servo changed the law on its own (sg_servo_law_t.event).
enum sg_servo_law_event {
    SG_LAW_EVENT_NONE = 0,
    SG_LAW_EVENT_DONE = 1,         ///< a slide or rotation reached its end: hold
    SG_LAW_EVENT_FT_STALE = 2,     ///< no trustworthy F/T (the supervisor's OPEN_LOOP): hold
    SG_LAW_EVENT_VEL_STALE = 3,    ///< a finger's board silent for velocity_max_age: hold
    SG_LAW_EVENT_VEL_INVALID = 4   ///< a finger's newest window used fewer than two chips: hold
};

/// The slip law as the servo runs it: the law (as set, then as stepped), what it counted, its newest
/// event, and the windows waiting for their pair.
typedef struct sg_servo_law {
    sg_slip_law_t law;
    uint64_t steps;                 ///< steps taken
    uint64_t pairs;                 ///< of them, on a window of each finger
    uint32_t events;                ///< changes the servo made (a new one when this grows)
    uint8_t event;                  ///< sg_servo_law_event of the newest
    uint8_t event_from;             ///< the sg_slip_kind it left
    uint8_t event_finger;           ///< VEL_STALE / VEL_INVALID: bit k for finger k+1
    uint32_t event_flags;           ///< the supervisor flags then (FT_STALE: which box, and why)
    uint64_t event_us;              ///< when, µs
    double event_f_d;               ///< N, the hold's start
    double pending_vdt[2][3];       ///< per finger since the last step: Σ v·dt in {S_k}
    double pending_dt[2];           ///< Σ dt, s
    uint32_t pending[2];            ///< windows
    uint8_t pending_valid[2];       ///< the newest one used ≥ 2 chips
    uint64_t idle_since_us;         ///< hold with no finger: stepped every 10 ms from here
} sg_servo_law_t;

/// Servo configuration.
typedef struct sg_servo_config {
    uint32_t period_us;              ///< loop period, µs, 500..10000 (2000: 500 Hz; 1000: 1 kHz)
    sg_force_pi_config_t pi;         ///< core_c force PI (its dt is set from period_us)
    sg_setpoint_config_t setpoint;   ///< core_c setpoint path (k_f, ±V_max)
    sg_supervisor_config_t supervisor;
    /// Per box: Net F/T counts per N, > 0: the box's cfgcpf over its force unit in N (1e6 for a box set to N
    /// with 10⁶ counts per N; 250000 counts per lbf give 56202 counts per N). NetFTClient.counts_per_force.
    float counts_per_force[SG_SERVO_BOXES];
    float counts_per_torque[SG_SERVO_BOXES]; ///< per box: counts per N·m, > 0 (cfgcpt over the torque unit)
    int32_t priority;                ///< real time: SCHED_FIFO priority 1..99 to ask for, 0: do not ask
    uint8_t lock_memory;             ///< real time: 1 to mlockall (undone at stop)
    uint32_t spin_us;                ///< real time, SCHED_FIFO only: sleep to this long before a deadline, then
                                     ///< spin to it, µs, ≤ period/2 (100: 10 % of a core at 1 kHz)
} sg_servo_config_t;

/// One period, as the drain returns it.
typedef struct sg_servo_tick {
    uint64_t t_us;          ///< when the tick ran, µs
    uint64_t deadline_us;   ///< when it was due, µs
    uint32_t flags;         ///< supervisor flags
    uint8_t mode;           ///< sg_servo_mode
    uint8_t gripper_state;  ///< state of the newest gripper telemetry (sg_gripper_state), 255 before any
    uint16_t command_seq;   ///< sequence of the command sent this tick
    float f_d;              ///< grasp force controlled to, N
    float f_n;              ///< measured grasp force −(F_z1 + F_z2)/2, N (tare removed)
    float voltage;          ///< voltage commanded, V (0 when nothing was sent)
    float ft[SG_SERVO_BOXES][6];    ///< newest wrench per finger in {S1}, {S2}, tare removed, N, N·m
    float ft_age[SG_SERVO_BOXES];   ///< age of each box's newest usable record at the tick, s (−1: none yet)
    float v[SG_SERVO_BOXES][3];     ///< newest velocity window per finger (v_x, v_y, ω), m/s, rad/s
} sg_servo_tick_t;

/// One velocity-sensor window (VELSENSE_TELEMETRY) with its arrival time.
typedef struct sg_servo_window {
    uint64_t arrival_us;  ///< host time of arrival, µs
    uint32_t time_us;     ///< the board's own clock at the end of the window, µs
    float dt;             ///< the window's length on the board's clock, s
    float v[3];           ///< fused (v_x, v_y, ω) in {S_i}, m/s, m/s, rad/s
    float residual;       ///< relative residual ε/(‖v_o‖+1e−3) before any rejection (sg_velsense_fusion_t)
    int16_t counts[6];    ///< counts per chip and axis in the window, chip-major (x₁, y₁, x₂, y₂, x₃, y₃)
    uint8_t valid_mask;   ///< chips in sync for the whole window
    uint8_t used_mask;    ///< chips used by the fusion (0: no estimate)
    int8_t rejected;      ///< chip dropped by the outlier rejection, 0..2, or −1
    uint8_t flags;        ///< sg_velsense_flag bits
} sg_servo_window_t;

/// Any other frame of a link (gripper telemetry, replies), for the Python side's request/reply logic.
typedef struct sg_servo_frame {
    uint64_t arrival_us;
    uint8_t link;          ///< sg_servo_link
    sg_proto_frame_t frame;
} sg_servo_frame_t;

/// Per-box RDT accounting (same rules as slipgrip.devices.netft.SequenceTracker).
typedef struct sg_servo_box_stats {
    uint64_t packets;       ///< datagrams received
    uint64_t records;       ///< records accepted (new, in order)
    uint64_t lost;          ///< sequence numbers never seen
    uint64_t out_of_order;  ///< late records that filled a gap (not used)
    uint64_t duplicates;    ///< records already seen (not used)
    uint64_t malformed;     ///< datagrams that were not whole 36-byte records
    uint64_t status_errors; ///< accepted records with a nonzero status word
    uint64_t restarts;      ///< records far behind: a new stream
} sg_servo_box_stats_t;

/// A consistent copy of the state (sg_servo_snapshot).
typedef struct sg_servo_snapshot {
    uint64_t now_us;                 ///< time of the newest tick, µs
    uint64_t ticks;                  ///< ticks run
    uint64_t late_ticks;             ///< ticks that ran more than one period after their deadline
    uint64_t skipped_periods;        ///< periods given up after falling behind (no burst to catch up)
    uint32_t flags;                  ///< flags of the newest tick
    uint8_t mode;
    float f_d, f_n, voltage;
    float ft[SG_SERVO_BOXES][6];
    uint64_t ft_arrival_us[SG_SERVO_BOXES];
    uint8_t ft_seen[SG_SERVO_BOXES];
    uint32_t ft_status[SG_SERVO_BOXES];
    sg_servo_box_stats_t box[SG_SERVO_BOXES];
    uint64_t window_arrival_us[SG_SERVO_BOXES]; ///< arrival of each finger's newest window, µs (0: none)
    uint64_t windows[SG_SERVO_BOXES];           ///< windows received per finger
    uint8_t link_up[SG_SERVO_LINKS];            ///< 1 while the link's fd works
    uint8_t link_open[SG_SERVO_LINKS];          ///< 1 when the link has an fd (or in lockstep)
    uint32_t link_failures[SG_SERVO_LINKS];     ///< times a link's fd failed
    uint32_t rearms;                            ///< gripper re-armed after a new fd
    sg_proto_decoder_t decoder[SG_SERVO_LINKS]; ///< counters of each link's decoder
    uint64_t tick_overflow, window_overflow, frame_overflow, tx_overflow; ///< lost to full rings, counted
    int32_t gripper_state;           ///< newest gripper telemetry state, −1 before any
    uint8_t realtime;                ///< the thread runs SCHED_FIFO
    uint8_t memory_locked;           ///< mlockall succeeded
    int32_t realtime_errno;          ///< why SCHED_FIFO was refused (0: granted or not asked)
    int32_t mlock_errno;             ///< why mlockall was refused (0: granted or not asked)
    uint8_t cpu_latency_held;        ///< /dev/cpu_dma_latency held at 0 µs while running (asked with priority)
    int32_t cpu_latency_errno;       ///< why it could not be opened (0: held or not asked)
    uint8_t running;                 ///< the real-time thread runs
} sg_servo_snapshot_t;

/// Ring of T: a fixed array with a read and a write count (lossless until full).
typedef struct sg_servo_tick_ring { sg_servo_tick_t item[SG_SERVO_TICK_RING]; uint64_t head, tail; } sg_servo_tick_ring_t;
typedef struct sg_servo_window_ring { sg_servo_window_t item[SG_SERVO_WINDOW_RING]; uint64_t head, tail; } sg_servo_window_ring_t;
typedef struct sg_servo_frame_ring { sg_servo_frame_t item[SG_SERVO_FRAME_RING]; uint64_t head, tail; } sg_servo_frame_ring_t;

/// Bytes queued towards one link.
typedef struct sg_servo_tx { uint8_t data[SG_SERVO_TX_BYTES]; uint32_t len; } sg_servo_tx_t;

/// RDT state of one box.
typedef struct sg_servo_box {
    uint8_t seen;
    uint8_t good;                           ///< 1 once a record with usable data arrived (status: no fault,
                                            ///< no saturation); wrench and arrival_us are of the newest such
    uint32_t last_seq;
    uint8_t got[SG_SERVO_SEQ_BYTES];  ///< bit per sequence number behind last_seq: 1 = received
    uint32_t status;
    uint64_t arrival_us;
    float wrench[6];                        ///< newest, N and N·m, before the tare
    sg_servo_box_stats_t stats;
} sg_servo_box_t;

struct sg_servo_rt;

/// The servo. Allocate zeroed (it is large: ~2 MB of rings), then sg_servo_init.
typedef struct sg_servo {
    sg_servo_config_t cfg;
    sg_force_pi_t pi;
    sg_setpoint_t setpoint;
    uint8_t mode;
    float f_d_request;
    float f_d_last;
    float sine_amplitude;            ///< N: f_d of each tick is f_d_request + A·sin(2π f (deadline − start)); 0: off
    float sine_frequency;            ///< Hz
    uint64_t sine_start_us;          ///< servo clock of phase 0, µs
    float tare[SG_SERVO_BOXES][6];
    uint8_t open_loop;               ///< 1 while the PI is held open loop by the supervisor
    uint8_t rearm_pending;           ///< send GRIPPER_ARM before the next command
    uint16_t command_seq;
    sg_proto_decoder_t decoder[SG_SERVO_LINKS];
    sg_servo_box_t box[SG_SERVO_BOXES];
    sg_servo_window_t last_window[SG_SERVO_BOXES];
    uint64_t windows[SG_SERVO_BOXES];
    int32_t gripper_state;
    uint8_t link_up[SG_SERVO_LINKS];
    uint8_t link_open[SG_SERVO_LINKS];
    uint32_t link_failures[SG_SERVO_LINKS];
    uint32_t rearms;
    uint64_t ticks, late_ticks, skipped_periods, now_us;
    uint32_t flags;
    float f_n, voltage;
    uint64_t tick_overflow, window_overflow, frame_overflow, tx_overflow;
    sg_servo_tick_ring_t tick_ring;
    sg_servo_window_ring_t window_ring[SG_SERVO_BOXES];
    sg_servo_frame_ring_t frame_ring;
    sg_servo_tx_t tx[SG_SERVO_LINKS];
    sg_servo_law_t law;              ///< the slip law stepped on the velocity windows (sg_servo_set_law)
    struct sg_servo_rt *rt;          ///< the real-time thread, NULL in lockstep
} sg_servo_t;

/// Defaults: 500 Hz, core_c's paper gains, 50 ms / 45 N supervisor, 1e6 counts per N and N·m, SCHED_FIFO 80,
/// mlockall, 100 µs spin.
void sg_servo_default_config(sg_servo_config_t *cfg);

/// Validates cfg (period, counts, supervisor; the PI and setpoint through core_c) and resets self. Returns
/// SG_OK, SG_ERR_NULL, SG_ERR_RANGE or SG_ERR_NONFINITE (self then unusable).
sg_status_t sg_servo_init(sg_servo_t *self, const sg_servo_config_t *cfg);

/// Sets what the servo commands: mode and the grasp force f_d (N; clamped to ±max_force by the supervisor).
/// Leaving FORCE resets the PI; a sinusoidal reference (sg_servo_set_sine) ends. Returns SG_ERR_RANGE for an unknown mode, SG_ERR_NONFINITE for a NaN f_d
/// (nothing changed then).
sg_status_t sg_servo_set_target(sg_servo_t *self, uint8_t mode, float f_d);

/// Adds amplitude·sin(2π·frequency·(t − start_us)) to f_d at every tick, t the tick's deadline (µs, the
/// servo's clock), so a sinusoidal reference keeps the servo's own time however late the caller runs.
/// amplitude N, finite, ≥ 0 (0 switches it off); frequency Hz, finite, 0 < f < half the loop rate. Every
/// sg_servo_set_target switches it off (set the target first). SG_ERR_NONFINITE / SG_ERR_RANGE refuse.
sg_status_t sg_servo_set_sine(sg_servo_t *self, float amplitude, float frequency, uint64_t start_us);

/// Makes `law` the slip law the servo steps (copied; the counters, the last event and the windows waiting
/// for their pair stay the servo's); in FORCE mode its f_d is the request at once. From then on, as each
/// velocity window arrives (in the real-time thread: at once, however late the caller), once both fingers
/// sent one since the last step — or one, in a hold, when the other finger's board is silent or its newest
/// window used fewer than two chips — the law steps on the fingers' dt-weighted mean velocity and the
/// newest F/T wrench, in {M}, with their mean dt; its f_d becomes the request while the mode is FORCE. A slide
/// or rotation that is done, or any law but the hold whose F/T goes open loop or whose velocity goes stale
/// or invalid, becomes a hold (slip-avoidance with law->hold.cfg from max(f_d, f_min); a done one from its
/// last f_d) and the event is recorded. A hold with no finger giving velocity steps every 10 ms with no slip
/// term. SG_ERR_RANGE for an unknown kind.
sg_status_t sg_servo_set_law(sg_servo_t *self, const sg_slip_law_t *law);

/// A consistent copy of the law, its counters and its last event.
void sg_servo_get_law(sg_servo_t *self, sg_servo_law_t *out);

/// Replaces the tare (12 values: finger 1 Fx..Tz, finger 2 Fx..Tz, N and N·m) subtracted from each wrench.
sg_status_t sg_servo_set_tare(sg_servo_t *self, const float *tare);

/// Bytes from link `link` that arrived at now_us: decoded; velocity windows and other frames go to rings.
void sg_servo_feed_serial(sg_servo_t *self, uint32_t link, const uint8_t *data, size_t len, uint64_t now_us);

/// One RDT datagram from box `box` that arrived at now_us (1..40 records of 36 big-endian bytes). A record
/// whose status reports saturation or a device fault is counted and its status kept (the supervisor flags
/// it), but its counts are not used: the box's wrench and arrival stay those of its newest usable record.
void sg_servo_feed_ft(sg_servo_t *self, uint32_t box, const uint8_t *data, size_t len, uint64_t now_us);

/// One period at now_us (due at deadline_us): supervisor, force PI and setpoint, the command queued for the
/// gripper, a tick record in the ring.
void sg_servo_tick(sg_servo_t *self, uint64_t now_us, uint64_t deadline_us);

/// Queues frame bytes towards link `link` (a request from the Python side). Returns SG_ERR_RANGE when the
/// queue cannot take them (counted in tx_overflow). In real time the thread writes them at once.
sg_status_t sg_servo_queue_tx(sg_servo_t *self, uint32_t link, const uint8_t *data, size_t len);

/// Moves up to cap queued bytes for link `link` to out; returns how many.
size_t sg_servo_take_tx(sg_servo_t *self, uint32_t link, uint8_t *out, size_t cap);

/// Marks link `link` failed (1) or working (0) — lockstep and tests; the thread does this itself.
void sg_servo_set_link_failed(sg_servo_t *self, uint32_t link, uint8_t failed);

/// Drains up to cap records, oldest first; each returns the count.
uint32_t sg_servo_drain_ticks(sg_servo_t *self, sg_servo_tick_t *out, uint32_t cap);
uint32_t sg_servo_drain_windows(sg_servo_t *self, uint32_t finger, sg_servo_window_t *out, uint32_t cap);
uint32_t sg_servo_drain_frames(sg_servo_t *self, sg_servo_frame_t *out, uint32_t cap);

/// A consistent copy of the state.
void sg_servo_snapshot(sg_servo_t *self, sg_servo_snapshot_t *out);

/// Starts the real-time thread on the device fds (−1: absent), which it owns from now on (and closes at
/// stop). fds are made non-blocking. Returns SG_OK, SG_ERR_STATE (already running) or SG_ERR_RANGE (the
/// thread could not start). SCHED_FIFO (with a PM QoS CPU latency of 0 µs through /dev/cpu_dma_latency)
/// and mlockall are asked for as configured; the snapshot says whether they were granted and why not.
sg_status_t sg_servo_start(sg_servo_t *self, int gripper_fd, int velsense1_fd, int velsense2_fd, int ft1_fd,
                           int ft2_fd);

/// Hands a new fd for serial link `link` to the running thread (after the old one failed: a re-plugged
/// cable). The thread closes the old one; for the gripper in FORCE mode it re-arms before commanding again.
sg_status_t sg_servo_set_fd(sg_servo_t *self, uint32_t link, int fd);

/// Waits until more than `seen` velocity windows (both fingers together) have arrived or timeout_us passed;
/// returns the count. Call without holding the GIL (cffi releases it).
uint64_t sg_servo_wait_windows(sg_servo_t *self, uint64_t seen, uint32_t timeout_us);

/// Stops and joins the thread, closes its fds, undoes mlockall. Safe without a thread.
void sg_servo_stop(sg_servo_t *self);

/// CLOCK_MONOTONIC now, µs (the servo's clock in real time).
uint64_t sg_servo_monotonic_us(void);

#ifdef __cplusplus
}
#endif

#endif
