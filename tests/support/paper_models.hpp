// The paper's two plants ("Simulation Results and Discussion"), shared by the tests:
//   y(t) − 0.9321 y(t−1) = −0.1717 u(t−4) + 0.9329 ξ(t)
//   y(t) − 1.8954 y(t−1) + 0.8981 y(t−2) = 0.7975 u(t−4) − 0.7758 u(t−5) + ξ(t)
#pragma once

#include <delaylab/model.hpp>

#include <vector>

namespace delaylab::test {

inline ArxModel first_order(int d = 3) { return {{-0.9321}, {-0.1717}, d, 0.9329}; }
inline ArxModel second_order(int d = 3) { return {{-1.8954, 0.8981}, {0.7975, -0.7758}, d, 1.0}; }

// Both plants in both forms: Eqs. 6-7 (KFP) and Eq. 28 (MKFP).
inline std::vector<StateSpace> paper_state_spaces(int d = 3) {
  return {augmented_state_space(first_order(d)), disturbance_augmented_state_space(first_order(d)),
          augmented_state_space(second_order(d)), disturbance_augmented_state_space(second_order(d))};
}

}  // namespace delaylab::test
