// GoogleTest main for the FEM tests: deal.II's MPI_InitFinalize sets up MPI and p4est (and
// finalises them after the tests); one thread per rank so two ranks share two cores fairly.
#include <gtest/gtest.h>

#include <deal.II/base/mpi.h>

int main(int argc, char** argv) {
  dealii::Utilities::MPI::MPI_InitFinalize mpi(argc, argv, 1);
  ::testing::InitGoogleTest(&argc, argv);
  // Only rank 0 prints, so a two-rank run reads like a serial one (failures on any rank still
  // fail the run through the exit status).
  if (dealii::Utilities::MPI::this_mpi_process(MPI_COMM_WORLD) != 0) {
    auto& listeners = ::testing::UnitTest::GetInstance()->listeners();
    delete listeners.Release(listeners.default_result_printer());
  }
  const int status = RUN_ALL_TESTS();
  return dealii::Utilities::MPI::max(status, MPI_COMM_WORLD);
}
