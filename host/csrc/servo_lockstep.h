/// Lockstep: the simulated plant (host/csrc/plant_gripper.h) and the host servo (servo.h) advanced together
/// in simulated time, one servo period at a time, with bytes passing both ways through the real codecs:
/// the gripper's and the velocity boards' frames as the boards send them, and each F/T sample as the
/// 36-byte big-endian RDT record a Net F/T box would send. The servo runs exactly what it runs in real
/// time. Host-only, deterministic for a plant seed.
#ifndef SG_SERVO_LOCKSTEP_H
#define SG_SERVO_LOCKSTEP_H

#include <stdint.h>
#include "servo.h"

#ifdef __cplusplus
extern "C" {
#endif

struct sg_plant_gripper;

/// What the lockstep carries between calls: the next plant F/T sample to deliver and the RDT sequence.
typedef struct sg_servo_lockstep {
    uint32_t ft_seq;    ///< first plant F/T sample not yet delivered
    uint32_t rdt_seq;   ///< sequence number of the next record (per box, the same for both)
    uint8_t tick_due;   ///< 1: the last run stopped on a window before that period's tick (run next call)
} sg_servo_lockstep_t;

/// Starts at the plant's current F/T sample (older ones are not delivered), rdt sequence 1.
void sg_servo_lockstep_init(sg_servo_lockstep_t *self, const struct sg_plant_gripper *plant);

/// Runs up to max_us (whole servo periods; at least one), returning early when a new velocity window
/// arrived and stop_on_window is 1 — before that period's tick, which runs first on the next call: so the
/// caller's controller reacts to the window before the servo's next tick, as it does in real time (it wakes
/// on the window's arrival, and the tick comes at the end of the period). Returns the µs advanced, or −1 if
/// the plant diverged.
int64_t sg_servo_lockstep_run(sg_servo_lockstep_t *self, sg_servo_t *servo, struct sg_plant_gripper *plant,
                              uint32_t max_us, uint8_t stop_on_window);

/// Runs the tick a run stopped before (after the caller reacted to the window); nothing when none is due.
void sg_servo_lockstep_complete(sg_servo_lockstep_t *self, sg_servo_t *servo, struct sg_plant_gripper *plant);

/// Encodes one RDT record (36 bytes, big-endian: rdt_sequence, ft_sequence, status, Fx..Tz counts).
void sg_servo_rdt_record(uint8_t out[36], uint32_t rdt_sequence, uint32_t ft_sequence, uint32_t status,
                         const int32_t counts[6]);

#ifdef __cplusplus
}
#endif

#endif
