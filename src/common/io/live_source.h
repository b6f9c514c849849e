// A frame source that runs on its own clock: a camera, or a recording played like one
// (PacedSource). Next() blocks until the next frame arrives; frames nobody took in time are
// lost at the source (its capture ring overwritten), not queued.
#pragma once

#include <string>

#include "common/io/sequence_reader.h"

namespace dslam::common {

class LiveSource : public SequenceReader {
 public:
  int size() const override { return -1; }
  // Frames lost before Next() could deliver them. Any thread.
  virtual int missed() const = 0;
  // Frame rate the source runs at (0 = unknown, e.g. paced by recorded timestamps).
  virtual double fps() const = 0;
};

}  // namespace dslam::common
