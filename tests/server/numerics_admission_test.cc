// The numerics admission rule alone (server/numerics_admission.h): who may
// take units of a pinned job, of a job not pinned yet, and who pins it.
#include "server/numerics_admission.h"

#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace scoe {
namespace {

using ::testing::HasSubstr;
using ::testing::IsEmpty;

constexpr bool kLearner = true;
constexpr bool kEvaluator = false;

TEST(NumericsAdmission, APinnedJobTakesItsOwnFingerprintAndNeverPinsAgain) {
  for (bool learner : {kLearner, kEvaluator}) {
    NumericsAdmission a = AdmitNumerics("j1", "avx2", "avx2", learner, {});
    EXPECT_TRUE(a.admit);
    EXPECT_FALSE(a.pin);
    EXPECT_THAT(a.refusal, IsEmpty());
  }
}

TEST(NumericsAdmission, APinnedJobRefusesOtherFingerprintsWhateverTheLearners) {
  NumericsAdmission a =
      AdmitNumerics("j1", "avx2", "avx512", kEvaluator, {"avx512"});
  EXPECT_FALSE(a.admit);
  EXPECT_FALSE(a.pin);
  EXPECT_EQ(a.refusal,
            "job j1 is pinned to numerics avx2; this worker has avx512");
  EXPECT_FALSE(AdmitNumerics("j1", "avx2", "avx512", kLearner, {}).admit);
}

TEST(NumericsAdmission, APinnedJobRefusesAnOldWorkerAndSaysToUpgrade) {
  NumericsAdmission a = AdmitNumerics("j7", "avx2", "", kEvaluator, {});
  EXPECT_FALSE(a.admit);
  EXPECT_EQ(a.refusal,
            "job j7 is pinned to numerics avx2; this worker sent no numerics "
            "fingerprint (it predates them): upgrade it");
}

TEST(NumericsAdmission, ALearnerAlwaysTakesAnUnpinnedJobAndPinsIt) {
  NumericsAdmission a =
      AdmitNumerics("j1", "", "avx512", kLearner, {"avx2", "plain"});
  EXPECT_TRUE(a.admit);
  EXPECT_TRUE(a.pin);
  EXPECT_THAT(a.refusal, IsEmpty());
}

TEST(NumericsAdmission, AnOldWorkerTakesAnUnpinnedJobButNeverPinsIt) {
  for (bool learner : {kLearner, kEvaluator}) {
    NumericsAdmission a = AdmitNumerics("j1", "", "", learner, {"avx2"});
    EXPECT_TRUE(a.admit);
    EXPECT_FALSE(a.pin);
  }
}

TEST(NumericsAdmission, AnEvaluatorWithNoLearnerConnectedTakesAndPins) {
  NumericsAdmission a = AdmitNumerics("j1", "", "avx2", kEvaluator, {});
  EXPECT_TRUE(a.admit);
  EXPECT_TRUE(a.pin);
}

TEST(NumericsAdmission, AnEvaluatorSharingAConnectedLearnersFingerprintPins) {
  NumericsAdmission a =
      AdmitNumerics("j1", "", "avx2", kEvaluator, {"avx512", "", "avx2"});
  EXPECT_TRUE(a.admit);
  EXPECT_TRUE(a.pin);
}

TEST(NumericsAdmission, AnEvaluatorNoConnectedLearnerSharesIsRefused) {
  // An old learner (empty fingerprint) counts as a learner the evaluator
  // does not match.
  for (const std::vector<std::string>& learners :
       {std::vector<std::string>{"avx512"}, std::vector<std::string>{""},
        std::vector<std::string>{"avx512", "plain"}}) {
    NumericsAdmission a = AdmitNumerics("j3", "", "avx2", kEvaluator, learners);
    EXPECT_FALSE(a.admit);
    EXPECT_FALSE(a.pin);
    EXPECT_EQ(a.refusal,
              "job j3 is not pinned to a numerics fingerprint yet and no "
              "connected learner has this worker's (avx2): a job takes its "
              "learner's numerics");
  }
}

TEST(NumericsAdmission, TheRefusalNamesTheJob) {
  EXPECT_THAT(AdmitNumerics("sweep-abc", "x", "y", kEvaluator, {}).refusal,
              HasSubstr("job sweep-abc "));
}

}  // namespace
}  // namespace scoe
