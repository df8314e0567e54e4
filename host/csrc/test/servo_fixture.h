/// A servo with the default configuration, checked and zeroed (free() it), for the servo's C tests.
#ifndef SG_SERVO_FIXTURE_H
#define SG_SERVO_FIXTURE_H

#include <stdlib.h>

#include "servo.h"
#include "sg_test.h"

static sg_servo_t *new_servo(void)
{
    sg_servo_t *s = calloc(1, sizeof *s);
    sg_servo_config_t cfg;
    sg_servo_default_config(&cfg);
    SG_CHECK(sg_servo_init(s, &cfg) == SG_OK);
    return s;
}

#endif
