// The IPOPT reference backend is built on the NLP driver and lives in nlp/: include
// "swarmpc/nlp/ipopt_qp_solver.h". Kept for the qp/ tests that compare against it.
#pragma once

#include "swarmpc/nlp/ipopt_qp_solver.h"
