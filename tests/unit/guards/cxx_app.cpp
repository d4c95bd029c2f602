// cxx_app.cpp - dat.h included from C++ (core_build_guards.sh: g++ -std=c++17
// -Wall -Wextra -Werror in each arithmetic, linked against the C dat.o and
// run): one Algorithm 2 step of a hand-checkable case.
#include <cstring>

#include "dat/dat.h"

int main()
{
    static dat_agent_t agent;
    dat_config_t cfg;
    std::memset(&cfg, 0, sizeof cfg);
    cfg.algorithm = DAT_ALG2_INI_FREE;
    cfg.dim = 1;
    cfg.num_neighbors = 1;
    cfg.alpha = dat_from_double(1.0);
    cfg.beta = dat_from_double(1.0);
    cfg.gamma = dat_from_double(1.0);
    cfg.kappa = dat_from_double(1.0);
    cfg.dt = dat_from_double(0.5);
    if (dat_init(&agent, &cfg) != DAT_OK) {
        return 1;
    }
    dat_sensors_t s;
    std::memset(&s, 0, sizeof s);
    s.rel_pos[0][0] = dat_relpos_from_double(0.5);
    dat_real_t u[DAT_MAX_DIM], w[DAT_MAX_DIM];
    if (dat_step(&agent, &s, nullptr, u, w) != DAT_OK) {
        return 2;
    }
    // w = ups - alpha y = -0.5; u = -alpha y + beta w + gamma sgn(w) = -0.5 - 0.5 - 1
    return (dat_to_double(w[0]) == -0.5 && dat_to_double(u[0]) == -2.0) ? 0 : 3;
}
