/* Uses the installed library: a two-tap ZV-like shaper and one SOS section; exit 0 when their
 * outputs are what the arithmetic says. Built by CMake (find_package) and by pkg-config. */
#include <stdio.h>

#include "ishape.h"

int main(void)
{
    static const uint32_t delays[2] = {0u, 3u};
    static const double gains[2] = {0.5, 0.5};
    static const double sos[6] = {0.5, 0.5, 0.0, 1.0, -0.5, 0.0};
    static double buffer[ISHAPE_DIGITAL_BUFFER_LEN(3u, 1u)];
    static double state[ISHAPE_SOS_STATE_LEN(1u)];
    ishape_digital_f64 d;
    ishape_sos_f64 s;
    double y[5];
    const double x[5] = {1.0, 1.0, 1.0, 1.0, 1.0};
    if (ishape_digital_init_f64(&d, delays, gains, 2u, buffer, 4u) != ISHAPE_OK ||
        ishape_sos_init_f64(&s, sos, 1u, state) != ISHAPE_OK) {
        puts("init failed");
        return 1;
    }
    ishape_digital_process_f64(&d, x, y, 5u);
    if (y[0] != 0.5 || y[2] != 0.5 || y[3] != 1.0 || y[4] != 1.0) {
        puts("digital output wrong");
        return 1;
    }
    /* y0 = 0.5; z0 = 0.5 + 0.25 = 0.75; y1 = 0.5 + 0.75 = 1.25 */
    if (ishape_sos_step_f64(&s, 1.0) != 0.5 || ishape_sos_step_f64(&s, 1.0) != 1.25) {
        puts("sos output wrong");
        return 1;
    }
    puts("consumer: ishape works");
    return 0;
}
