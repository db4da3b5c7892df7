#pragma once
/// Command-line options of `toolpose replay`: how poses are formed (toolposed reads the same
/// options with its own parser, service/options.hpp).

#include <string>

#include <CLI/App.hpp>

#include "toolpose/machine/pose_pipeline.hpp"

namespace toolpose::tools {

/// Adds --pose-on cycle|frame and --cycle-timeout MS.
void add_pose_forming_options(CLI::App& cmd, std::string& pose_on, double& cycle_timeout_ms);

/// Adds --reference FRAME and --tool FRAME (docs/interface.md, "Any frame pair").
void add_frame_options(CLI::App& cmd, std::string& reference, std::string& tool);

/// The machine with the frame pair asked for (empty names keep the machine file's); throws
/// UsageError for an unknown frame, listing the frames.
std::shared_ptr<const machine::Machine> with_frames(std::shared_ptr<const machine::Machine> m,
                                                    const std::string& reference,
                                                    const std::string& tool);

/// The pipeline of a machine; throws UsageError for options the machine cannot take
/// (--pose-on sync without a SYNC COB-ID).
machine::PosePipeline make_pipeline(const machine::MachineSetup& setup,
                                    const machine::PipelineOptions& options);

/// The pipeline options; throws UsageError for a bad Euler order or timeout.
machine::PipelineOptions pipeline_options_from(const std::string& pose_on, double cycle_timeout_ms,
                                               const std::string& euler_order);

}  // namespace toolpose::tools
