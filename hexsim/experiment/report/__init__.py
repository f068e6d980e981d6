"""An experiment's report: the summary over legs, the tables and figures, the files of its
output folder and reading them back, the results across scenarios, and frame strips."""

from hexsim.experiment.report.files import load_result as load_result
from hexsim.experiment.report.files import write_report as write_report
