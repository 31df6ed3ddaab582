#include "speechface/options.h"

#include "speechface/error.h"
#include "speechface/model/model.h"
#include "speechface/synth/synthesizer.h"

namespace speechface {

int OptionTable::parse(const std::string &s) const {
  for (const OptionName &n : names)
    if (s == n.nick) return n.value;
  throw Error(std::string(what) + " must be " + choices() + ", not '" + s + "'");
}

const char *OptionTable::nick(int value) const {
  for (const OptionName &n : names)
    if (n.value == value) return n.nick;
  return "?";
}

std::string OptionTable::choices() const {
  std::string out;
  for (size_t i = 0; i < names.size(); ++i) {
    if (i) out += i + 1 == names.size() ? " or " : ", ";
    out += names[i].nick;
  }
  return out;
}

const OptionTable &mapping_names() {
  static const OptionTable t{"mapping",
                             {{int(Mapping::Paper), "paper", "The paper's d = R_s^T (s - s_i), eq. (11)"},
                              {int(Mapping::Conditional), "conditional",
                               "Conditional expectation of d under the cluster's Gaussian"}}};
  return t;
}

const OptionTable &selection_names() {
  static const OptionTable t{"selection",
                             {{int(Selection::Hard), "hard", "Nearest cluster by Mahalanobis distance, eq. (8)"},
                              {int(Selection::Soft), "soft",
                               "Blend of clusters weighted by p(cluster | speech)"}}};
  return t;
}

const OptionTable &eyes_names() {
  static const OptionTable t{
      "eyes",
      {{int(Eyes::Speech), "speech",
        "Driven by the speech through the face's clusters, like the rest of the face (the paper)"},
       {int(Eyes::Open), "open", "Open at the model's mean aperture, no blinks"},
       {int(Eyes::Blink), "blink",
        "Open, with natural blinks (about 17 a minute, 0.29 s each; seeded by blink-seed)"}}};
  return t;
}

const OptionTable &texture_names() {
  static const OptionTable t{
      "texture",
      {{int(MouthTexture::Pca), "pca", "The mouth's texture from the texture PCA, eq. (2) (the paper)"},
       {int(MouthTexture::Frames), "frames",
        "The mouth's texture from the speaker's own nearest training frame, where the model has them"}}};
  return t;
}

const OptionTable &motion_range_names() {
  static const OptionTable t{
      "motion range",
      {{int(MotionRange::Speaker), "speaker",
        "The shared stage's mouth mapped through its quantiles onto the speaker's own range in training"},
       {int(MotionRange::Voice), "voice",
        "The shared stage's departures from its closed and median mouth, in eye-corner distances, added to "
        "the speaker's: the voice's own range"}}};
  return t;
}

const OptionTable &feature_norm_names() {
  static const OptionTable t{
      "feature normalisation",
      {{int(FeatureNorm::None), "none", "Raw MFCCs (the paper)"},
       {int(FeatureNorm::Cmvn), "cmvn", "Running cepstral mean/variance normalisation"},
       {int(FeatureNorm::SpeechCmvn), "speech-cmvn",
        "Running CMVN from the training speech's statistics, updated on speech frames only"}}};
  return t;
}

const OptionTable &photometric_names() {
  static const OptionTable t{
      "photometric normalisation",
      {{int(Photometric::MeanVariance), "meanvar", "Each texture's channels to zero mean, unit variance"},
       {int(Photometric::None), "none", "Raw RGB"}}};
  return t;
}

}  // namespace speechface
